"""Phoneme and viseme tables (spec ch08-11 §2.4, §2.5, §5.1), as arrays.

- :data:`IPA_PHONEMES`: the book's Table 11.2, 37 American English phonemes ``(IPA value, name, example)``.
- :data:`DEMO_CODES`: the FacialAnim demo's codes 0..37 (0 = silence, then Table 11.2's phonemes in
  alphabetical order); the CD's ``Phoneme.ipa`` remaps IPA values onto them.
- :data:`FACE_MESHES` and :data:`DEMO_VISEME`: the demo's 10 face meshes and which one each code
  shows (``DEMO_VISEME[code]``; 0 = neutral, i.e. no target). :data:`CORRECTED_VISEME` is the
  spec's corrected preset (M/B/P closed, UW/W/OW rounded, F/V on FF).
- :data:`RHUBARB_OF_CODE`: Rhubarb Lip Sync's mouth shapes A-H and X for each code.
- :data:`ARPABET_TO_CODE`: ARPAbet (CMUdict, pocketsphinx) phones onto the demo codes; diphthongs
  the book's set lacks (AY, AW, OY) are split into two codes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "IPA_PHONEMES", "IPA_BY_NAME", "NAME_BY_IPA", "DEMO_CODES", "DEMO_CODE_BY_NAME", "DEMO_CODE_OF_IPA",
    "FACE_MESHES", "DEMO_VISEME", "CORRECTED_VISEME", "RHUBARB_SHAPES", "RHUBARB_OF_CODE",
    "ARPABET_TO_CODE", "arpabet_codes", "phoneme_codes", "demo_remap_table", "SILENCE",
]

#: Table 11.2 exactly: (IPA Unicode value, phoneme, example word). The book gives "Cut" for both ah and k.
IPA_PHONEMES: tuple[tuple[int, str, str], ...] = (
    (0x0069, "iy", "Feel"), (0x026A, "ih", "Fill"), (0x00E6, "ae", "Carry"), (0x0251, "aa", "Father"),
    (0x028C, "ah", "Cut"), (0x0254, "ao", "Lawn"), (0x0259, "ax", "Ago"), (0x0065, "ey", "Ate"),
    (0x025B, "eh", "Ten"), (0x025A, "er", "Turn"), (0x006F, "ow", "Own"), (0x028A, "uh", "Pull"),
    (0x0075, "uw", "Crew"), (0x0062, "b", "Big"), (0x0070, "p", "Put"), (0x0064, "d", "Dug"),
    (0x0074, "t", "Talk"), (0x0067, "g", "Go"), (0x006B, "k", "Cut"), (0x0066, "f", "Forever"),
    (0x0076, "v", "Veil"), (0x0073, "s", "Sit"), (0x007A, "z", "Lazy"), (0x03B8, "th", "Think"),
    (0x00F0, "dh", "Then"), (0x0283, "sh", "She"), (0x0292, "zh", "Azure"), (0x006C, "l", "Length"),
    (0x0279, "r", "Rip"), (0x006A, "y", "Yacht"), (0x0077, "w", "Water"), (0x0068, "hh", "Help"),
    (0x006D, "m", "Marry"), (0x006E, "n", "Never"), (0x014B, "nx", "Sing"), (0x02A7, "ch", "Chin"),
    (0x02A4, "jh", "Joy"),
)
IPA_BY_NAME: dict[str, int] = {name: ipa for ipa, name, _ in IPA_PHONEMES}
NAME_BY_IPA: dict[int, str] = {ipa: name for ipa, name, _ in IPA_PHONEMES}

#: LISET's silence label (0x005F '_'): code 0.
SILENCE = 0

#: The demo's codes: index = code. 0 is silence; 1..37 Table 11.2's phonemes alphabetically.
DEMO_CODES: tuple[str, ...] = ("sil",) + tuple(sorted(IPA_BY_NAME))
DEMO_CODE_BY_NAME: dict[str, int] = {n: i for i, n in enumerate(DEMO_CODES)}
DEMO_CODE_OF_IPA: dict[int, int] = {ipa: DEMO_CODE_BY_NAME[name] for ipa, name, _ in IPA_PHONEMES}

#: The demo's ``enum FaceBlend``: mesh id -> mesh name in ``faces.x``.
FACE_MESHES: tuple[str, ...] = ("neutral", "blink", "consonant", "aaa", "eee", "iii", "ooo", "uuu", "fff", "smile")
_M = {n: i for i, n in enumerate(FACE_MESHES)}

_DEMO_VISEME_BY_NAME = {
    "sil": "neutral", "aa": "aaa", "ae": "aaa", "ah": "aaa", "ao": "aaa", "ax": "aaa", "b": "fff", "ch": "consonant",
    "d": "iii", "dh": "consonant", "eh": "eee", "er": "consonant", "ey": "eee", "f": "fff", "g": "consonant",
    "hh": "consonant", "ih": "iii", "iy": "iii", "jh": "consonant", "k": "consonant", "l": "consonant",
    "m": "consonant", "n": "consonant", "nx": "consonant", "ow": "ooo", "p": "consonant", "r": "consonant",
    "s": "iii", "sh": "consonant", "t": "consonant", "th": "consonant", "uh": "consonant", "uw": "consonant",
    "v": "fff", "w": "consonant", "y": "uuu", "z": "consonant", "zh": "consonant",
}
#: Face mesh id shown for each demo code (spec §2.5, the CD demo's ``g_PhonemeSet``), odd entries kept.
DEMO_VISEME: NDArray[np.int32] = np.array([_M[_DEMO_VISEME_BY_NAME[n]] for n in DEMO_CODES], np.int32)

_CORRECTED = dict(_DEMO_VISEME_BY_NAME, b="consonant", p="consonant", m="consonant", d="consonant", s="iii",
                  uw="ooo", uh="ooo", w="ooo", y="iii", er="ooo", f="fff", v="fff")
#: The spec's corrected preset: bilabials on the closed "consonant" mesh, rounded vowels and W on "ooo".
CORRECTED_VISEME: NDArray[np.int32] = np.array([_M[_CORRECTED[n]] for n in DEMO_CODES], np.int32)

#: Rhubarb Lip Sync's mouth shapes (its documentation): A closed (M B P), B slightly open with
#: clenched teeth (most consonants, EE), C open (EH AE), D wide open (AA), E slightly rounded
#: (AO ER), F puckered (UW OW W), G F/V, H L, X idle.
RHUBARB_SHAPES = "ABCDEFGHX"
_RHUBARB_BY_NAME = {
    "sil": "X", "m": "A", "b": "A", "p": "A",
    "aa": "D", "ae": "C", "ah": "C", "ax": "C", "eh": "C", "ey": "C", "ao": "E", "er": "E", "uh": "E",
    "uw": "F", "ow": "F", "w": "F", "f": "G", "v": "G", "l": "H",
    "iy": "B", "ih": "B", "y": "B", "r": "B", "ch": "B", "jh": "B", "sh": "B", "zh": "B", "d": "B", "t": "B",
    "dh": "B", "th": "B", "g": "B", "k": "B", "hh": "B", "n": "B", "nx": "B", "s": "B", "z": "B",
}
#: Index into :data:`RHUBARB_SHAPES` for each demo code.
RHUBARB_OF_CODE: NDArray[np.int32] = np.array([RHUBARB_SHAPES.index(_RHUBARB_BY_NAME[n]) for n in DEMO_CODES], np.int32)

#: ARPAbet phone (stress digits stripped) -> demo codes. Diphthongs become two codes.
ARPABET_TO_CODE: dict[str, tuple[int, ...]] = {n.upper(): (DEMO_CODE_BY_NAME[n],) for n in DEMO_CODES if n not in ("sil", "ax", "nx")}
ARPABET_TO_CODE.update({
    "SIL": (0,), "SP": (0,), "NG": (DEMO_CODE_BY_NAME["nx"],), "AX": (DEMO_CODE_BY_NAME["ax"],),
    "AY": (DEMO_CODE_BY_NAME["aa"], DEMO_CODE_BY_NAME["ih"]), "AW": (DEMO_CODE_BY_NAME["aa"], DEMO_CODE_BY_NAME["uh"]),
    "OY": (DEMO_CODE_BY_NAME["ao"], DEMO_CODE_BY_NAME["ih"]),
    # pocketsphinx noise phones
    "+NSN+": (0,), "+SPN+": (0,), "+BREATH+": (0,), "+COUGH+": (0,), "+NOISE+": (0,), "+SMACK+": (0,), "+UH+": (0,), "+UM+": (0,),
})


def arpabet_codes(phone: str) -> tuple[int, ...]:
    """Demo codes for an ARPAbet phone such as ``"AH0"`` (unknown phones: silence)."""
    p = phone.upper().rstrip("012")
    return ARPABET_TO_CODE.get(p, (0,))


def phoneme_codes(names: str | list[str]) -> list[int]:
    """Table 11.2 names (``"hh ah l ow"``) -> IPA values, e.g. for the book's script method."""
    items = names.split() if isinstance(names, str) else names
    try:
        return [IPA_BY_NAME[n.lower()] for n in items]
    except KeyError as exc:
        raise KeyError(f"{exc.args[0]!r} is not a Table 11.2 phoneme (have: {' '.join(IPA_BY_NAME)})") from None


def demo_remap_table(size: int = 1024) -> NDArray[np.uint32]:
    """IPA value -> demo code as a ConvLWV table built from Table 11.2 (silence and the rest: 0)."""
    tab = np.zeros(size, np.uint32)
    for ipa, code in DEMO_CODE_OF_IPA.items():
        tab[ipa] = code
    return tab
