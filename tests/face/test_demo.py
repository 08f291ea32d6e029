"""The FacialAnim demo: weights recorded per frame follow the phonemes; one audio track for the five clips."""

from __future__ import annotations

import wave

import numpy as np
import pytest

from conftest import shared_path
from kinema.demos import get, run_headless
from kinema.face.tables import DEMO_VISEME, FACE_MESHES
from kinema.io.phonemes import read_sequence

FPS = 30.0


def open_peaks(names: list[str], t: np.ndarray, weights: np.ndarray, clip_start_s: float, seq, lead_ms: float) -> list[tuple[float, float]]:
    """(phoneme time on the video's clock, time of the recorded 'aaa' weight's peak) for each
    phoneme showing the open mouth ("aaa") after one that does not; ``weights`` (frames, targets)."""
    w = weights[:, names.index("aaa")]
    mesh = DEMO_VISEME[seq.codes.astype(int)]
    out = []
    for i in range(1, len(seq)):
        if FACE_MESHES[mesh[i]] != "aaa" or FACE_MESHES[mesh[i - 1]] == "aaa" or seq.end[i] - seq.start[i] < 40:
            continue
        when = clip_start_s + (seq.start[i] - lead_ms) / 1000.0
        near = np.abs(t - when) <= 0.1
        if not near.any() or t[near][-1] > t[-1] - 0.05:
            continue
        j = np.flatnonzero(near)[np.argmax(w[near])]
        out.append((when, t[j]))
    return out


@pytest.mark.shared
@pytest.mark.parametrize("lead", [False, True])
def test_open_viseme_peaks_within_one_frame(lead):
    data = shared_path("book", "cd")
    demo = get("facialanim")(data)
    assert demo.source.startswith("Chap11")
    if lead:
        demo.on_key("l")
    frames = run_headless(demo, 6.0, FPS)  # speech1 (5.83 s) and the start of speech2
    assert frames.data["morph_weights"].shape == (180, 9)
    seq = read_sequence(data / "Chap11" / "Data" / "speech1.x")
    peaks = open_peaks(demo.face.morph_names, frames.times, frames.data["morph_weights"], 0.0, seq, 50.0 if lead else 0.0)
    assert len(peaks) >= 4
    for when, peak in peaks:
        assert abs(peak - when) <= 1.0 / FPS + 1e-9, (when, peak)


@pytest.mark.shared
def test_clips_play_in_turn_and_audio_track_is_their_sound(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    data = shared_path("book", "cd")
    demo = get("facialanim")(data)
    assert [c.name for c in demo.clips] == [f"speech{k}" for k in range(1, 6)]
    wav = demo.audio_track()
    assert wav is not None and tmp_path in wav.parents  # a cache file, never in the data folder
    with wave.open(str(wav)) as w:
        n, rate = w.getnframes(), w.getframerate()
        samples = np.frombuffer(w.readframes(n), "<i2")
    total = 0
    for k in range(1, 6):
        with wave.open(str(data / "Chap11" / "Data" / f"speech{k}.wav")) as w:
            part = np.frombuffer(w.readframes(w.getnframes()), "<i2")
        assert np.array_equal(samples[total: total + len(part)], part)
        total += len(part)
    assert n == total and rate == 22050
    # clip boundaries: speech2 starts where speech1's sound ends; phoneme time restarts at 0
    s2 = demo.clips[1].start
    assert s2 == pytest.approx(demo.clips[0].duration)
    assert demo.clip_at(s2 + 0.0101) == (1, 10.0)
    assert demo.clip_at(1.2345) == (0, 1234.0)  # spec item 31: seconds -> ms by truncation
    assert demo.clip_at(demo.total + 0.5)[0] == 0  # the cycle repeats


@pytest.mark.shared
def test_blink_and_keys():
    demo = get("facialanim")(shared_path("book", "cd"))
    blink = demo.face.morph_names.index("blink")
    assert demo.weights(3.150)[blink] == pytest.approx(1.0) and demo.weights(1.0)[blink] == 0.0
    w_book = demo.weights(0.8)
    demo.on_key("c")
    assert demo.schedule == "smooth"
    demo.on_key("c")
    w_co = demo.weights(0.8)
    assert not np.allclose(w_book, w_co)
    smile = demo.face.morph_names.index("smile")
    demo.snapshot(2.0)
    demo.on_key("s")
    assert demo.weights(2.0)[smile] == 0.0 and demo.weights(2.4)[smile] == pytest.approx(1.0)
    still = demo.snapshot(1.0).drawables[0].world
    demo.on_key("h")  # small head motion around the demo's fixed pose
    moving = [demo.snapshot(t).drawables[0].world for t in (1.0, 2.0, 3.0)]
    assert all(0 < np.abs(m - still).max() < 0.2 for m in moving)


def test_builtin_fallback_runs_without_book_data(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    demo = get("facialanim")(tmp_path)  # an empty folder: no CD data
    assert demo.source.startswith("built-in")
    frames = run_headless(demo, 2.0, 10.0)
    w = frames.data["morph_weights"]
    assert w.shape == (20, demo.face.n_morph_targets) and w.max() > 0.5
    d = demo.snapshot(0.55).drawables[0]
    assert d.positions is None and d.morph_weights is not None and d.morph_weights.max() > 0.5  # GPU morph
    demo.on_key("m")
    d = demo.snapshot(0.55).drawables[0]
    assert d.positions is not None and not np.allclose(d.positions, demo.face.positions)  # CPU morph
    assert demo.audio_track() is not None


@pytest.mark.shared
def test_face_mesh_targets_are_the_cd_meshes():
    import kinema
    from kinema.face import face_mesh

    meshes = kinema.load(shared_path("book", "cd", "Chap11", "Data", "faces.x")).meshes
    face = face_mesh(meshes)
    assert face.morph_names == ["aaa", "eee", "iii", "ooo", "uuu", "fff", "consonant", "blink", "smile"]
    demo = get("facialanim")(shared_path("book", "cd"))
    w = np.zeros(9, np.float32)
    w[0] = 1.0  # "aaa" alone: the drawn face is the CD's aaa mesh
    p, _ = demo._posed_face(w)
    assert np.abs(p - meshes[1].positions).max() < 1e-5
    w[:] = 0.0
    w[7], w[8] = 0.5, 0.25  # blink and smile add their deltas over the base (channel mixer)
    p, _ = demo._posed_face(w)
    expect = meshes[0].positions + 0.5 * (meshes[8].positions - meshes[0].positions) + 0.25 * (meshes[9].positions - meshes[0].positions)
    assert np.abs(p - expect).max() < 1e-5
