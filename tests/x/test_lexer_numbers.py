"""The text lexer's numbers are exactly Python's ``float``/``int`` of the same text, on its lean
path (short ``-?digits[.digits]``) and on the general one (long mantissas, exponents, '+')."""

import numpy as np

from kinema.io.x.lexer import tokenize_text
from kinema.io.x.tokens import FLOAT, INT, NAME

HEAD = b"xof 0303txt 0032\n"


def _words(rng: np.random.Generator, n: int) -> list[str]:
    out = []
    for _ in range(n):
        form = rng.integers(0, 8)
        ip = str(rng.integers(0, 10 ** rng.integers(1, 10)))
        fp = str(rng.integers(0, 10 ** rng.integers(1, 12))).zfill(int(rng.integers(1, 12)))
        sign = ["", "-", "+"][rng.integers(0, 3)] if form > 2 else ["", "-"][rng.integers(0, 2)]
        if form == 0:
            w = sign + ip
        elif form in (1, 2, 3):
            w = sign + ip + "." + fp
        elif form == 4:
            w = sign + "." + fp
        elif form == 5:
            w = sign + ip + "." + fp + "e" + str(rng.integers(-30, 30))
        elif form == 6:
            w = sign + ip + fp + fp + "." + fp  # long mantissa: the general path
        else:
            w = sign + ip + "."
        out.append(w)
    return out


def test_numbers_match_python_exactly():
    rng = np.random.default_rng(7)
    words = _words(rng, 4000) + ["0", "-0", "-0.0", "0.000000", "123456789012345", "1234567890.12345", "12345678901234.56", "999999999999999.9"]
    seps = [";", ",", " ", ";\r\n", " ;,", "}"]
    text = "".join(w + seps[i % len(seps)] + ("{" if seps[i % len(seps)] == "}" else "") for i, w in enumerate(words))
    tk = tokenize_text(HEAD + text.encode())
    nums = [t for t in range(len(tk)) if tk.kind[t] in (INT, FLOAT)]
    assert len(nums) == len(words)
    for t, w in zip(nums, words):
        want = float(w)
        is_int = all(ch.isdigit() for ch in w.lstrip("+-")) and w.lstrip("+-") != ""
        assert tk.kind[t] == (INT if is_int else FLOAT), w
        got = float(tk.num[t])
        assert got == want and np.signbit(got) == np.signbit(want), (w, got, want)
        assert tk.text(t) == w


def test_number_like_words_stay_names():
    tk = tokenize_text(HEAD + b"3DSMax 12a 1.5.6 -x 1.#QNAN0; 2/3 ")
    kinds = [int(k) for k in tk.kind]
    assert kinds[:3] == [NAME, NAME, NAME] and tk.text(0) == "3DSMax" and tk.text(2) == "1.5.6"
    assert kinds[3] == NAME and kinds[4] == FLOAT and np.isnan(tk.num[4])
