"""kinema.audio: decoding (checked against ffmpeg), the null sink's clock, the timeline, MP4 muxing (ffprobe)."""

from __future__ import annotations

import shutil
import subprocess
import time

import numpy as np
import pytest

from kinema.audio import Playback, Sound, Timeline, device_available, load_sound, play, tone, write_wav
from kinema.errors import InputError
from kinema.timing import AudioClock, Clock, FrameClock


def ffmpeg() -> str:
    exe = shutil.which("ffmpeg")
    if exe is None:
        pytest.skip("needs ffmpeg")
    return exe


def ffmpeg_pcm(path, rate=None, channels=1) -> np.ndarray:
    """The first audio stream of ``path`` as ``(N, channels)`` float32, decoded by the ffmpeg CLI (not PyAV)."""
    cmd = [ffmpeg(), "-v", "error", "-i", str(path), "-map", "0:a:0"]
    cmd += ["-ar", str(rate)] if rate else []
    out = subprocess.run(cmd + ["-f", "f32le", "-"], capture_output=True, check=True).stdout
    return np.frombuffer(out, np.float32).reshape(-1, channels)


def ffprobe_streams(path) -> dict[str, dict[str, float]]:
    exe = shutil.which("ffprobe") or pytest.skip("needs ffprobe")
    out = subprocess.run([exe, "-v", "error", "-show_entries", "stream=codec_type,start_time,duration", "-of", "csv=p=0", str(path)],
                         capture_output=True, text=True, check=True).stdout
    res = {}
    for line in out.split():
        kind, start, dur = line.split(",")
        res[kind] = {"start": float(start), "duration": float(dur)}
    return res


def onset(x: np.ndarray, rate: int, threshold: float = 0.1) -> float:
    return float(np.argmax(np.abs(x) > threshold)) / rate


def click_wav(path, rate=44100, silence=0.5, duration=1.0):
    """Silence, then a 1 kHz tone from ``silence`` seconds."""
    s = tone(1000, duration, rate, 1).samples.copy()
    s[: int(silence * rate)] = 0
    return write_wav(path, Sound(s, rate))


# -- decoding -------------------------------------------------------------------------------
def test_load_sound_matches_ffmpeg(tmp_path):
    p = write_wav(tmp_path / "t.wav", tone(440, 0.75, 44100, 2))
    s = load_sound(p)
    assert (s.rate, s.channels, s.frames) == (44100, 2, 33075)
    assert s.duration == pytest.approx(0.75)
    np.testing.assert_allclose(s.samples, ffmpeg_pcm(p, channels=2), atol=2e-4)


def test_load_sound_resamples(tmp_path):
    p = write_wav(tmp_path / "t.wav", tone(440, 1.0, 22050, 1))
    s = load_sound(p, rate=48000, channels=2)
    assert (s.rate, s.channels) == (48000, 2)
    assert s.duration == pytest.approx(1.0, abs=0.005)
    spec = np.abs(np.fft.rfft(s.samples[:, 1]))
    peak = np.argmax(spec) * s.rate / len(s.samples)
    assert peak == pytest.approx(440, abs=1.5)


def test_load_sound_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_sound(tmp_path / "nope.wav")
    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"this is not a sound file at all" * 10)
    with pytest.raises(InputError) as e:
        load_sound(bad)
    assert "bad.wav" in str(e.value)


# -- playback on the null sink ----------------------------------------------------------------
def test_null_sink_advances_with_real_time():
    pb = play(tone(440, 5.0), sink="null")
    assert pb.backend == "null" and pb.playing
    t0 = time.perf_counter()
    time.sleep(0.2)
    pos, wall = pb.position(), time.perf_counter() - t0
    assert wall - 0.02 <= pos <= wall + 0.02
    pb.pause()
    held = pb.position()
    time.sleep(0.05)
    assert pb.position() == held
    pb.seek(3.0)
    assert pb.position() == pytest.approx(3.0)
    pb.resume()
    time.sleep(0.05)
    assert 3.04 <= pb.position() <= 3.2
    pb.close()


def test_null_sink_end_and_loop():
    once = Playback(tone(440, 0.5), sink="null", start=False)
    once.seek(0.45)
    once.resume()
    time.sleep(0.1)
    assert once.position() == 0.5 and once.finished
    loop = Playback(tone(440, 0.5), loop=True, sink="null", start=False)
    loop.seek(1.2)  # monotonic position, the file position wraps
    assert loop.position() == pytest.approx(1.2) and loop.offset() == pytest.approx(0.2)
    assert not loop.finished


def test_device_sink_without_device_is_a_clear_error():
    if device_available():
        pytest.skip("this machine has an audio device")
    with pytest.raises(InputError, match="audio device"):
        Playback(tone(), sink="device")
    assert play(tone(), sink="auto").backend == "null"


def test_sample_block_wraps_when_looping():
    s = Sound(np.arange(10, dtype=np.float32)[:, None], 10)
    pb = Playback(s, loop=True, sink="null", start=False)
    assert pb._samples(8, 5)[:, 0].tolist() == [8, 9, 0, 1, 2]
    pb.loop = False
    assert pb._samples(8, 5)[:, 0].tolist() == [8, 9, 0, 0, 0]


# -- clocks ---------------------------------------------------------------------------------
def test_audio_clock_is_the_audio_position():
    pb = Playback(tone(440, 5.0), sink="null", start=False)
    clock = AudioClock(pb)
    assert isinstance(clock, Clock)
    pb.seek(1.25)
    assert clock.now() == pytest.approx(1.25)
    frames = FrameClock(30)
    frames.step(45)
    assert frames.now() == 1.5 and AudioClock(frames).now() == 1.5


def test_timeline_follows_sound_then_frames():
    tl = Timeline(Playback(tone(440, 10.0), sink="null", start=False))
    time.sleep(0.1)
    t = tl.tick(1.0)  # dt ignored: the sound drives time
    assert 0.09 <= t <= 0.2
    tl.set_speed(2.0)  # not 1: sound paused, frames drive time
    assert not tl.playback.playing
    assert tl.tick(0.5) == pytest.approx(t + 1.0)
    tl.set_speed(1.0)  # sound moved to the picture's time and resumed
    assert tl.playback.playing and tl.playback.position() == pytest.approx(t + 1.0, abs=0.01)
    tl.toggle()
    held = tl.tick(1.0)
    assert not tl.playback.playing and tl.tick(1.0) == held
    silent = Timeline()
    assert silent.tick(0.25) == 0.25


# -- muxing -----------------------------------------------------------------------------------
def _write(path, audio, loop, frames=60, fps=30):
    from kinema.render.video import VideoWriter

    with VideoWriter(path, fps, (64, 48), audio=audio, audio_loop=loop) as w:
        for i in range(frames):
            w.write(np.full((48, 64, 3), i * 3 % 256, np.uint8))


def test_mux_streams_start_together_and_cut_to_video(tmp_path):
    wav = click_wav(tmp_path / "c.wav", duration=1.3)
    _write(tmp_path / "once.mp4", wav, False)
    _write(tmp_path / "loop.mp4", wav, True)
    once, loop = ffprobe_streams(tmp_path / "once.mp4"), ffprobe_streams(tmp_path / "loop.mp4")
    for s in (once, loop):
        assert s["video"]["start"] == 0 and s["audio"]["start"] == 0
        assert s["video"]["duration"] == pytest.approx(2.0)
    assert once["audio"]["duration"] == pytest.approx(1.3, abs=0.025)
    assert loop["audio"]["duration"] == pytest.approx(2.0, abs=0.025)


def test_mux_sample_zero_at_frame_zero(tmp_path):
    """The tone starts 0.5 s into the wav: decoded from the MP4 by ffmpeg it starts at 0.5 s too
    (AAC's encoder delay is hidden by the edit list), and a looped copy again at 1.3 + 0.5 s."""
    wav = click_wav(tmp_path / "c.wav", silence=0.5, duration=1.3)
    _write(tmp_path / "loop.mp4", wav, True, frames=75)
    pcm = ffmpeg_pcm(tmp_path / "loop.mp4", rate=48000)[:, 0]
    assert onset(pcm, 48000) == pytest.approx(0.5, abs=0.005)
    second = pcm[int(1.35 * 48000):]
    assert 1.35 + onset(second, 48000) == pytest.approx(1.8, abs=0.005)


def test_device_position_is_the_dac_sample():
    """The device sink's arithmetic, driven by hand: after a block handed over at DAC time 10.0,
    the position at stream time 10.0 + d is that block's first sample + d, never past what was handed over."""
    from types import SimpleNamespace

    s = Sound(np.arange(48000, dtype=np.float32)[:, None] / 48000, 48000)
    pb = Playback(s, sink="null", start=False)
    clock = SimpleNamespace(time=0.0)
    pb.backend, pb._stream, pb._playing = "device", clock, True
    out = np.zeros((480, 1), np.float32)
    pb._callback(out, 480, SimpleNamespace(outputBufferDacTime=10.0), None)
    assert out[0, 0] == 0 and out[-1, 0] == pytest.approx(479 / 48000)
    pb._callback(out, 480, SimpleNamespace(outputBufferDacTime=10.01), None)  # second block: samples 480..959
    assert out[0, 0] == pytest.approx(480 / 48000)
    clock.time = 10.01
    assert pb.position() == pytest.approx(480 / 48000)
    clock.time = 10.015
    assert pb.position() == pytest.approx(720 / 48000)
    clock.time = 11.0  # the stream stalled: not beyond the 960 samples handed over
    assert pb.position() == pytest.approx(960 / 48000)


def test_bad_audio_fails_before_the_video_exists(tmp_path):
    from kinema.render.video import VideoWriter

    bad = tmp_path / "bad.wav"
    bad.write_bytes(b"not a sound" * 20)
    with pytest.raises(InputError, match="bad.wav"):
        VideoWriter(tmp_path / "out.mp4", 30, (64, 48), audio=bad)
    assert not (tmp_path / "out.mp4").exists()


def test_timeline_goes_on_by_frames_after_the_sound_ends():
    tl = Timeline(Playback(tone(440, 0.2), sink="null", start=False))
    time.sleep(0.1)
    assert 0.09 <= tl.tick(0.05) <= 0.2  # following the sound
    time.sleep(0.15)
    assert tl.playback.finished and tl.tick(0.05) == pytest.approx(0.2)  # the end of the sound
    assert tl.tick(0.05) == pytest.approx(0.25) and tl.tick(0.05) == pytest.approx(0.3)  # then frames


# -- mixing ------------------------------------------------------------------------------------
def test_mix_places_loops_and_clips():
    from kinema.audio import mix

    one = Sound(np.full((100, 1), 0.25, np.float32), 1000)  # 0.1 s of 0.25 at 1 kHz
    out = mix([(0.0, one, True), (0.5, one), (0.52, Sound(np.full((10, 2), 0.8, np.float32), 1000))],
              duration=1.0, rate=1000, channels=2)
    assert (out.rate, out.frames, out.channels) == (1000, 1000, 2)
    s = out.samples
    np.testing.assert_allclose(s[:500], 0.25)            # the loop alone, repeated to the end
    np.testing.assert_allclose(s[500:520], 0.5)           # loop + the second copy from 0.5 s
    np.testing.assert_allclose(s[520:530], 1.0)           # 0.25 + 0.25 + 0.8 = 1.3, clipped
    np.testing.assert_allclose(s[600:], 0.25)             # the second copy ended at 0.6 s
    late = mix([(-0.05, one)], 0.2, rate=1000, channels=1).samples[:, 0]  # started before the track
    assert late[:50].tolist() == [0.25] * 50 and not late[50:].any()


def test_mix_resamples_frequency_preserved():
    from kinema.audio import mix

    out = mix([(0.0, tone(440, 1.0, 22050, 1))], 1.0, rate=48000, channels=1)
    spec = np.abs(np.fft.rfft(out.samples[:, 0]))
    assert np.argmax(spec) * 48000 / out.frames == pytest.approx(440, abs=1.5)


def test_wave_with_an_unknown_codec_is_an_input_error(tmp_path):
    # found by the format fuzz (tests/fuzz/formats.py): FFmpeg opens the stream but has no decoder,
    # and load_sound read codec_context.channels of None (AttributeError)
    import struct

    from kinema.errors import InputError

    fmt = struct.pack("<HHIIHH", 0x9999, 1, 8000, 16000, 2, 16)
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"data" + struct.pack("<I", 64) + bytes(64)
    p = tmp_path / "odd.wav"
    p.write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)
    with pytest.raises(InputError, match="codec cannot be decoded") as ei:
        load_sound(p)
    assert ei.value.path == p


def test_wave_tags_that_are_not_utf8_decode(tmp_path):
    # found by the format fuzz: a LIST INFO title in another encoding made av.open raise UnicodeDecodeError
    import struct

    fmt = struct.pack("<HHIIHH", 1, 1, 8000, 16000, 2, 16)
    info = b"INFO" + b"INAM" + struct.pack("<I", 4) + b"\xff\xfeA\x00"
    body = (b"WAVE" + b"fmt " + struct.pack("<I", 16) + fmt + b"LIST" + struct.pack("<I", len(info)) + info
            + b"data" + struct.pack("<I", 64) + bytes(64))
    p = tmp_path / "tagged.wav"
    p.write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)
    assert load_sound(p).samples.shape == (32, 1)
