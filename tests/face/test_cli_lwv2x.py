"""``kinema lwv2x``: the CD's ConvLWV from the command line."""

from __future__ import annotations

import json

import pytest

from conftest import shared_path
from kinema.cli import main

from .test_lwv import make_lwv


@pytest.mark.shared
def test_lwv2x_speech1_matches_cd(tmp_path, capsys):
    data = shared_path("book", "cd", "Chap11", "Data")
    out = tmp_path / "s1.x"
    assert main(["lwv2x", str(data / "speech1.lwv"), str(out), "--ipa", str(data / "Phoneme.ipa"), "--save-ipa", str(tmp_path / "db.json")]) == 0
    assert out.read_bytes() == (data / "speech1.x").read_bytes()
    assert "66 phonemes" in capsys.readouterr().out
    db = json.loads((tmp_path / "db.json").read_text())
    assert db["0x025b"] == 10 and db["0x0062"] == 6
    # never overwrite without --force; with it, the same bytes again
    assert main(["lwv2x", str(data / "speech1.lwv"), str(out), "--ipa", str(data / "Phoneme.ipa")]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["lwv2x", str(data / "speech1.lwv"), str(out), "--ipa", str(tmp_path / "db.json"), "--force"]) == 0
    assert out.read_bytes() == (data / "speech1.x").read_bytes()


def test_lwv2x_identity_set_and_clear(tmp_path):
    src = tmp_path / "a.lwv"
    src.write_bytes(make_lwv([(0, 441, b"0x005f"), (441, 4410, b"0x025b"), (4410, 8820, b"0x0074")]))
    out = tmp_path / "a.x"
    assert main(["lwv2x", str(src), str(out)]) == 0
    text = out.read_text()
    assert "  95; 0; 10;,  // 0x005f" in text and "  603; 10; 100;,  // 0x025b" in text and "  116; 100; 200;;  // 0x0074" in text
    assert main(["lwv2x", str(src), str(out), "--clear", "--set", "0x025b=3", "--force"]) == 0
    text = out.read_text()
    assert "  0; 0; 10;," in text and "  3; 10; 100;," in text and "  0; 100; 200;;" in text


@pytest.mark.parametrize("payload, message", [(b"RIFF\x00\x00", "not a RIFF WAVE"), (None, "no LISET marks")])
def test_lwv2x_bad_input_writes_nothing(tmp_path, capsys, payload, message):
    src = tmp_path / "bad.lwv"
    if payload is None:  # a plain .wav: the RIFF form without LISET's marks
        raw = make_lwv([(0, 441, b"0x005f")])
        payload = raw[: raw.find(b"LIST")]
    src.write_bytes(payload)
    out = tmp_path / "out.x"
    assert main(["lwv2x", str(src), str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and str(src) in err and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == [src]


def test_lwv2x_bad_arguments(tmp_path, capsys):
    src = tmp_path / "a.lwv"
    src.write_bytes(make_lwv([(0, 441, b"0x005f")]))
    assert main(["lwv2x", str(src), str(tmp_path / "a.txt")]) == 2
    assert main(["lwv2x", str(tmp_path / "missing.lwv"), str(tmp_path / "a.x")]) == 2
    assert main(["lwv2x", str(src), str(tmp_path / "a.x"), "--set", "banana"]) == 2
    err = capsys.readouterr().err
    assert "must be an .x" in err and "no such file" in err and "IPA=CODE" in err
