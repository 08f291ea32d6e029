"""LISET .lwv reading, ConvLWV remapping and the PhonemeSequence .X (spec ch08-11 §2.2-2.4, acceptance 26, 29)."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from kinema.errors import FormatError
from kinema.io import x
from kinema.io.lwv import RemapTable, lwv_to_sequence, parse_lwv, read_ipa, read_lwv
from kinema.io.phonemes import PHONEME_SEQUENCE_GUID, PhonemeSequence, read_sequence, read_sequences, write_convlwv
from kinema.face.tables import DEMO_CODE_OF_IPA, demo_remap_table

from conftest import shared_path

BOOK_PSEQ = """xof 0303txt 0032
PhonemeSequence PSEQ {
  5;
  116; 0; 30;, // 0x0074
  603; 30; 200;, // 0x025b
  115; 200; 230;, // 0x0073
  116; 230; 270;, // 0x0074
  95; 270; 468;; // 0x005f
}
"""


def _mark(start: int, end: int, label: bytes) -> bytes:
    n = (len(label) + 1 + 3) // 4 * 4
    return struct.pack("<QQI", start, end, n) + label.ljust(n, b"\0")


def _list(kind: bytes, body: bytes) -> bytes:
    data = kind + body
    return b"LIST" + struct.pack("<I", len(data)) + data + (b"\0" if len(data) & 1 else b"")


def make_lwv(marks: list[tuple[int, int, bytes]], words: list[tuple[int, int, bytes]] | None = None, rate: int = 22050) -> bytes:
    """A .lwv laid out as LISET writes it: RIFF form (fmt + data), then LIST WPMK after it."""
    samples = np.zeros(rate // 2, np.int16).tobytes()
    fmt = struct.pack("<HHIIHH", 1, 1, rate, rate * 2, 2, 16)
    riff_body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"data" + struct.pack("<I", len(samples)) + samples
    riff = b"RIFF" + struct.pack("<I", len(riff_body)) + riff_body
    wm = b"".join(_mark(*w) for w in (words or []))
    pm = b"".join(_mark(*m) for m in marks)
    wpmk = _list(b"WPMK", _list(b"LCID", struct.pack("<I", 0x409)) + _list(b"WMRK", wm) + _list(b"PMRK", pm))
    return riff + wpmk


@pytest.mark.shared
@pytest.mark.parametrize("n", [1, 2])
def test_convlwv_reproduces_cd_speech_x_exactly(n):
    data = shared_path("book", "cd", "Chap11", "Data")
    lwv = read_lwv(data / f"speech{n}.lwv")
    seq = lwv_to_sequence(lwv, read_ipa(data / "Phoneme.ipa"))
    cd = read_sequence(data / f"speech{n}.x")
    # phoneme for phoneme (index, start, end) ...
    assert len(seq) == len(cd) == (66 if n == 1 else 96)
    assert np.array_equal(seq.codes, cd.codes) and np.array_equal(seq.start, cd.start) and np.array_equal(seq.end, cd.end)
    # ... and byte for byte, comments and CRLF included
    assert write_convlwv(seq) == (data / f"speech{n}.x").read_bytes()


@pytest.mark.shared
def test_cd_lwv_structure():
    data = shared_path("book", "cd", "Chap11", "Data")
    lwv = read_lwv(data / "speech1.lwv")
    assert (lwv.sample_rate, lwv.channels, lwv.bits, lwv.avg_bytes_per_sec, lwv.lcid) == (22050, 1, 16, 44100, 0x409)
    assert lwv.words.labels[:4] == ["I", "think", "we", "played"]
    assert lwv.phonemes.labels[:2] == ["0x005f", "0x0251+0x026a"]  # silence, then the diphthong of "I"
    # the first word starts where the leading silence ends: byte 18080 = 409.98 ms -> 409
    assert int(lwv.words.start[0]) == int(lwv.phonemes.end[0]) == 18080
    assert len(lwv.samples) == 257276 // 2


@pytest.mark.shared
def test_cd_ipa_table_is_table_11_2_in_demo_order():
    """The CD's Phoneme.ipa, read as 1024 DWORDs, is Table 11.2 mapped to the demo's alphabetical codes
    (plus two allophones LISET emits: dark l 0x026b -> L, flap 0x027e -> T)."""
    tab = read_ipa(shared_path("book", "cd", "Chap11", "Data", "Phoneme.ipa"))
    assert len(tab.table) == 1024
    expected = demo_remap_table()
    expected[0x026B] = DEMO_CODE_OF_IPA[0x006C]
    expected[0x027E] = DEMO_CODE_OF_IPA[0x0074]
    assert np.array_equal(tab.table, expected)
    assert tab([0x0062, 0x0261, 0x005F]).tolist() == [6, 0, 0]  # b -> 6 (B); script g and silence -> 0


def test_remap_database_rules():
    ident = RemapTable.identity()
    assert ident([603, 116, 5000]).tolist() == [603, 116, 5000]
    assert RemapTable.cleared()([603, 116, 95]).tolist() == [0, 0, 0]
    seq = read_sequence(BOOK_PSEQ.encode())
    assert seq.codes.tolist() == [116, 603, 115, 116, 95]
    assert [hex(c) for c in seq.codes] == ["0x74", "0x25b", "0x73", "0x74", "0x5f"]
    ident.set(0x025B, 1)
    assert ident(seq.codes).tolist() == [116, 1, 115, 116, 95]


def test_book_pseq_parses():
    seq = read_sequence(BOOK_PSEQ.encode())
    assert (len(seq), seq.name, seq.length_ms) == (5, "PSEQ", 469)


def test_ipa_json_roundtrip(tmp_path):
    tab = RemapTable.cleared()
    tab.set(0x025B, 10)
    tab.set(0x0074, 29)
    p = tmp_path / "t.json"
    p.write_text(tab.to_json())
    back = read_ipa(p)
    assert np.array_equal(back.table, tab.table)
    q = tmp_path / "t.ipa"
    q.write_bytes(tab.to_bytes())
    assert len(q.read_bytes()) == 4096 and np.array_equal(read_ipa(q).table, tab.table)


def test_synthetic_lwv_conversion_rules():
    # 44100 bytes/s: byte 441 = 10 ms, 4410*3+43 = 300.97 ms -> 300 (truncation)
    raw = make_lwv([(0, 441, b"0x005f"), (441, 13273, b"0x0251+0x026a"), (13273, 20000, b"0x0074")], [(441, 20000, b"hi")])
    lwv = parse_lwv(raw)
    seq = lwv_to_sequence(lwv)
    assert seq.codes.tolist() == [0x5F, 0x251, 0x74]
    assert seq.start.tolist() == [0, 10, 300] and seq.end.tolist() == [10, 300, 453]
    assert lwv.transcript() == "hi"


def test_template_roundtrip_generic_writer():
    """Phoneme/PhonemeSequence read and written by kinema.io.x in every encoding, GUIDs kept."""
    seq = PhonemeSequence([2, 3, 6, 2, 0], [0, 30, 200, 230, 270], [30, 200, 230, 270, 468], ipa=[0x74, 0x25B, 0x73, 0x74, 0x5F])
    text = write_convlwv(seq)
    xf = x.read(text)
    obj = xf.find_all("PhonemeSequence")[0]
    assert obj.guid == PHONEME_SEQUENCE_GUID
    assert str(xf.templates.get("Phoneme").guid).upper() == "12B0FB22-4F25-4ADB-BA00-E5B9C18A839D"
    for fmt in ("txt", "bin", "tzip", "bzip"):
        data = x.write(xf, None, format=fmt)
        back = read_sequences(data)
        assert len(back) == 1 and back[0].equals(seq) and back[0].name == "PSEQ", fmt
    # and the ConvLWV text itself round-trips exactly through our writer
    back = read_sequence(text)
    back.ipa = seq.ipa
    assert write_convlwv(back) == text


def test_last_sequence_wins_and_lookup_by_name():
    two = "xof 0303txt 0032\nPhonemeSequence A { 1; 1; 0; 10;; }\nPhonemeSequence B { 2; 2; 0; 5;, 3; 5; 9;; }\n"
    assert read_sequence(two.encode()).name == "B"
    assert read_sequence(two.encode(), "a").codes.tolist() == [1]
    with pytest.raises(FormatError, match="no PhonemeSequence called"):
        read_sequence(two.encode(), "C")
    with pytest.raises(FormatError, match="no PhonemeSequence object"):
        read_sequence(b"xof 0303txt 0032\nHeader { 1; 0; 1; }\n")


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda b: b[:8], "not a RIFF WAVE"),
        (lambda b: b"RIFX" + b[4:], "not a RIFF WAVE"),
        (lambda b: b[: b.find(b"LIST")], "no LISET marks"),
        (lambda b: b[:-7], "runs past"),
        (lambda b: b.replace(b"0x0074", b"0xZZ74"), "not hex IPA codes"),
        (lambda b: b.replace(struct.pack("<HH", 1, 1), struct.pack("<HH", 3, 1), 1), "16-bit PCM"),
    ],
)
def test_bad_lwv_is_a_clear_error(mutate, message):
    raw = make_lwv([(0, 441, b"0x005f"), (441, 882, b"0x0074")])
    with pytest.raises(FormatError, match=message):
        parse_lwv(mutate(raw))


def test_reversed_mark_is_an_error():
    with pytest.raises(FormatError, match="before it starts"):
        parse_lwv(make_lwv([(882, 441, b"0x0074")]))


# -- found by the format fuzz (tests/fuzz/formats.py)


def test_mark_past_the_audio_is_a_format_error_with_its_offset(tmp_path):
    # a mark ending at byte 2^63: ConvLWV's time rule overflowed into a negative time, which the
    # PhonemeSequence refused with an error naming no file
    p = tmp_path / "far.lwv"
    p.write_bytes(make_lwv([(0, 1 << 63, b"0x0259\0")]))
    with pytest.raises(FormatError, match=r"phoneme mark ends at byte 9223372036854775808, past the 22050 bytes of audio") as ei:
        read_lwv(p)
    assert ei.value.path == p and ei.value.offset is not None
    # a mark ending exactly at the end of the audio is how LISET writes the last one
    assert len(parse_lwv(make_lwv([(0, 22050, b"0x0259\0")])).phonemes) == 1


@pytest.mark.parametrize("label", [b"-0x5\0", b"0xffffffffffffffffff\0", b"0x0259+0x110000\0"])
def test_label_outside_unicode_is_a_format_error(label, tmp_path):
    p = tmp_path / "lbl.lwv"
    p.write_bytes(make_lwv([(0, 100, label)]))
    with pytest.raises(FormatError, match="not an IPA") as ei:
        read_lwv(p)
    assert ei.value.path == p


@pytest.mark.parametrize("text", ['{"0x025b": 1e400}', '{"0x025b": -1}', '{"0x025b": 4294967296}', '{"0x025b": NaN}'])
def test_json_remap_code_outside_a_dword_is_a_format_error(text, tmp_path):
    # 1e400 (infinity) raised OverflowError from int(); -1 and 2^32 an OverflowError from NumPy
    p = tmp_path / "t.json"
    p.write_text(text)
    with pytest.raises(FormatError, match="bad JSON remap table") as ei:
        read_ipa(p)
    assert ei.value.path == p
    with pytest.raises(FormatError, match="not a DWORD"):
        RemapTable.cleared().set(0x25B, -1)


@pytest.mark.parametrize("text, message", [
    ('{"mouthCues": [{"start": NaN, "end": 1, "value": "A"}]}', "mouth cue 0 runs from nan to 1.0 s"),
    ('{"mouthCues": [{"start": 2, "end": 1, "value": "A"}]}', "mouth cue 0 runs from 2.0 to 1.0 s"),
    ('{"mouthCues": [{"start": 1, "end": 2, "value": "A"}, {"start": 0, "end": 1, "value": "X"}]}', "mouth cue 1 runs from 0.0"),
    ('{"mouthCues": [], "metadata": 5}', "metadata is not an object"),
])
def test_bad_rhubarb_cues_are_format_errors(text, message, tmp_path):
    # found by the format fuzz: NaN and backwards cues loaded as they were; metadata 5 raised AttributeError
    from kinema.io.rhubarb import read_rhubarb_json

    p = tmp_path / "cues.json"
    p.write_text(text)
    with pytest.raises(FormatError, match=message) as ei:
        read_rhubarb_json(p)
    assert ei.value.path == p


def test_rhubarb_without_cues_is_idle(tmp_path):
    # found by the format fuzz: shape_at of an empty cue list raised IndexError
    from kinema.io.rhubarb import read_rhubarb_json

    p = tmp_path / "none.json"
    p.write_text('{"mouthCues": []}')
    assert read_rhubarb_json(p).shape_at(np.array([0.0, 1.0])) == ["X", "X"]
