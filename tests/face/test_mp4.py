"""FacialAnim rendered to an MP4: the sound is muxed from frame 0 and the mouth follows it (issue 13)."""

from __future__ import annotations

import wave

import numpy as np
import pytest

from conftest import shared_path
from kinema.cli import main
from kinema.face.lipsync import resample
from kinema.io.phonemes import read_sequence

from .test_demo import open_peaks

pytestmark = pytest.mark.gl


@pytest.mark.shared
def test_mp4_sound_starts_with_the_video_and_the_mouth_follows(tmp_path, monkeypatch):
    av = pytest.importorskip("av")
    from kinema.render import gl_available

    ok, why = gl_available()
    if not ok:
        pytest.skip(f"no headless OpenGL: {why}")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    cd = shared_path("book", "cd")
    out, poses = tmp_path / "face.mp4", tmp_path / "face.npz"
    fps = 30
    assert main(["demo", "facialanim", "--headless", "-o", str(out), "--duration", "3", "--fps", str(fps), "--size", "160x120",
                 "--samples", "0", "--poses", str(poses), "--data", str(cd)]) == 0
    with av.open(str(out)) as f:
        v, a = f.streams.video[0], f.streams.audio[0]
        v_start = float(v.start_time * v.time_base) if v.start_time is not None else 0.0
        a_start = float(a.start_time * a.time_base) if a.start_time is not None else 0.0
        rate = a.rate
        pcm = np.concatenate([fr.to_ndarray().astype(np.float64).mean(axis=0) if fr.to_ndarray().ndim == 2 else fr.to_ndarray()
                              for fr in f.decode(audio=0)])
    assert abs(v_start - a_start) < 1.0 / fps  # the streams start together
    # the sound in the file is speech1 from its first sample: envelopes line up within a frame
    with wave.open(str(cd / "Chap11" / "Data" / "speech1.wav")) as w:
        src = np.frombuffer(w.readframes(w.getnframes()), "<i2") / 32768.0
        src = resample(src, w.getframerate(), rate)[: int(3 * rate)]
    got = pcm[: len(src)] if pcm.ndim == 1 else pcm.reshape(-1)[: len(src)]
    hop = rate // 200  # 5 ms envelope
    env = lambda x: np.sqrt(np.convolve(x ** 2, np.ones(hop) / hop, mode="same"))[::hop]  # noqa: E731
    e1, e2 = env(src[: len(got)]), env(got)
    lags = np.arange(-20, 21)
    corr = [np.corrcoef(e1[max(0, -k): len(e1) - max(0, k)], e2[max(0, k): len(e2) - max(0, -k)])[0, 1] for k in lags]
    lag_ms = 5 * lags[int(np.argmax(corr))]
    print(f"streams start {v_start} {a_start}; audio envelope lag {lag_ms} ms, correlation {max(corr):.3f}")
    assert max(corr) > 0.8 and abs(lag_ms) <= 1000 / fps, (lag_ms, max(corr))
    # and the open-mouth viseme peaks, per rendered frame, within a frame of each phoneme
    rec = np.load(poses)
    assert rec["morph_weights"].shape == (3 * fps, 9)

    names = ["aaa", "eee", "iii", "ooo", "uuu", "fff", "consonant", "blink", "smile"]  # faces.x after "neutral"
    peaks = open_peaks(names, rec["times"], rec["morph_weights"], 0.0, read_sequence(cd / "Chap11" / "Data" / "speech1.x"), 0.0)
    assert len(peaks) >= 2
    for when, peak in peaks:
        assert abs(peak - when) <= 1.0 / fps + 1e-9


@pytest.mark.shared
def test_gpu_and_cpu_morph_draw_the_same_face(tmp_path):
    from kinema.demos import get
    from kinema.render import Renderer, gl_available

    ok, why = gl_available()
    if not ok:
        pytest.skip(f"no headless OpenGL: {why}")
    demo = get("facialanim")(shared_path("book", "cd"))
    from kinema.scene import Drawable, Snapshot

    r = Renderer((320, 240), samples=0)

    def picture(snap):  # without the caption (it names the morph path)
        snap.text = ""
        return r.render_image(snap)[..., :3].astype(int)

    try:
        t = 0.45  # mouth open on the "I" of "I think"
        snap = demo.snapshot(t)
        assert demo.gpu_morph and snap.drawables[0].positions is None
        gpu = picture(snap)
        demo.on_key("m")
        snap = demo.snapshot(t)
        assert snap.drawables[0].positions is not None
        cpu = picture(snap)
        base = picture(Snapshot([Drawable(demo.face, snap.drawables[0].world)] + snap.drawables[1:], snap.camera, snap.background,
                                snap.light_direction, snap.ambient))
    finally:
        r.release()
    differ = lambda a, b: int((np.abs(a - b).sum(axis=2) > 30).sum())  # noqa: E731
    assert differ(cpu, base) > 20  # the open mouth shows (against the neutral face)
    assert differ(gpu, cpu) <= differ(cpu, base) // 10  # GPU and CPU morph: the same picture
