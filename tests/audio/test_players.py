"""The players use the sound: ``kinema demo --headless`` muxes ``audio_track()``, the window follows it."""

from __future__ import annotations

import argparse
import time

import numpy as np
import pytest

from kinema.audio import Sound, tone, write_wav
from kinema.demos import Demo
from kinema.scene import Camera, Drawable, Material, Mesh, Snapshot

from .test_audio import ffmpeg_pcm, ffprobe_streams, onset


class Beep(Demo):
    name = "beep-test"
    title = "beep"
    audio_loop = True

    def __init__(self, wav):
        super().__init__(None)
        self.wav = wav
        self.mesh = Mesh("sq", [[-1, 1, 0], [1, 1, 0], [1, -1, 0], [-1, -1, 0]], [4], [0, 1, 2, 3], None, [Material()])

    def snapshot(self, t):
        return Snapshot([Drawable(self.mesh)], Camera(eye=np.array([0, 0, -4.0])), background=(0, 0, 0))

    def audio_track(self):
        return self.wav


def _wav(tmp_path):
    s = tone(1000, 0.6, 44100).samples.copy()
    s[: int(0.25 * 44100)] = 0  # the beep starts 0.25 s in
    return write_wav(tmp_path / "beep.wav", Sound(s, 44100))


@pytest.mark.gl
def test_headless_demo_video_carries_its_audio_track(tmp_path):
    from kinema.render.context import gl_available
    from kinema.render.demo_runner import run_demo

    ok, why = gl_available()
    if not ok:
        pytest.skip(f"no OpenGL 3.3 context through EGL: {why}")
    out = tmp_path / "beep.mp4"
    args = argparse.Namespace(name="beep-test", headless=True, output=out, fps=10.0, force=False, samples=0, time=None,
                              poses=None, skinning=None)
    assert run_demo(Beep(_wav(tmp_path)), args, (64, 48), 1.5) == 0
    s = ffprobe_streams(out)
    assert s["video"]["start"] == s["audio"]["start"] == 0
    assert s["video"]["duration"] == pytest.approx(1.5) and s["audio"]["duration"] == pytest.approx(1.5, abs=0.025)
    pcm = ffmpeg_pcm(out, rate=48000)[:, 0]
    assert onset(pcm, 48000) == pytest.approx(0.25, abs=0.005)  # looped: again at 0.6 + 0.25
    assert 0.7 + onset(pcm[int(0.7 * 48000):], 48000) == pytest.approx(0.85, abs=0.005)


def test_window_clock_follows_the_demo_sound(tmp_path, monkeypatch):
    from kinema.render.window import Script, _timeline

    monkeypatch.setenv("KINEMA_AUDIO", "null")
    demo = Beep(_wav(tmp_path))
    tl = _timeline(demo, None)
    assert tl.playback is not None and tl.playback.loop and tl.follows_audio
    time.sleep(0.1)
    assert tl.tick(5.0) == pytest.approx(tl.playback.position(), abs=0.005)
    assert 0.09 < tl.t < 0.3
    tl.close()
    assert _timeline(demo, Script(3)).playback is None  # scripted runs step a fixed dt, silently


def test_window_without_a_playable_sound_runs_silently(tmp_path, capsys):
    from kinema.render.window import _timeline

    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"junk" * 50)
    tl = _timeline(Beep(bad), None)
    assert tl.playback is None and tl.tick(0.5) == 0.5
    assert "no sound" in capsys.readouterr().err
