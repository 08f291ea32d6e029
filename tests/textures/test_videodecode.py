"""Video decoding on a worker thread: the frame for the time over 300 frames, looping, seeks, errors."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.render.videodecode import VideoDecoder, is_video_file

from .videos import colour, index_of, make_video

FPS = 30


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    return make_video(tmp_path_factory.mktemp("v") / "count.mp4", frames=300, fps=FPS)


def test_colour_code_round_trips():
    for k in (0, 1, 6, 7, 48, 49, 299, 342):
        img = np.empty((4, 4, 3), np.uint8)
        img[:] = colour(k)
        assert index_of(img) == k


def test_info_and_frame_for_time(video):
    with VideoDecoder(video) as d:
        assert (d.info.width, d.info.height, d.info.fps, d.info.frames) == (64, 48, 30.0, 300)
        assert d.frame_for(0.0) == 0 and d.frame_for(1 / 30) == 1 and d.frame_for(0.999 / 30) == 0
        assert d.frame_for(10.0) == 0 and d.frame_for(10.5) == 15  # looping
    with VideoDecoder(video, loop=False) as d:
        assert d.frame_for(10.5) == 299


def test_frame_at_time_over_300_frames_looping(video):
    """Every frame of two loops, at ⌊t·fps⌋ (exact with wait=True; the spec allows ±1)."""
    with VideoDecoder(video) as d:
        for k in range(0, 600):
            t = k / FPS + 0.3 / FPS
            fr = d.get(d.frame_for(t), wait=True)
            expected = math.floor(t * FPS) % 300
            assert fr.index == expected
            assert abs(index_of(fr.image) - expected) <= 1
        assert d.seeks <= 2  # the wrap is decoded ahead, not a seek per loop


def test_frame_after_seeks(video):
    with VideoDecoder(video) as d:
        for t in (5.0, 1.0, 9.9, 0.0, 3.3, 7.77, 2.0, 2.0 + 1 / 30):
            fr = d.get(d.frame_for(t), wait=True)
            assert abs(index_of(fr.image) - math.floor(t * FPS + 1e-6)) <= 1


def test_without_waiting_the_nearest_earlier_frame_is_shown(video):
    with VideoDecoder(video) as d:
        d.get(0, wait=True)
        fr = d.get(200)  # far ahead: not decoded yet -> an earlier frame now, the asked one soon
        assert fr is not None and fr.index <= 200
        deadline = time.monotonic() + 10
        while d.get(200).index != 200:
            assert time.monotonic() < deadline
            time.sleep(0.005)
        assert index_of(d.get(200).image) == 200


def test_realtime_playback_keeps_up_dropping_or_repeating(video):
    """Asking at the pace of a 60 Hz display (no waits): the shown frame stays within one frame
    of ⌊t·fps⌋ once the decoder has caught up."""
    with VideoDecoder(video) as d:
        d.get(0, wait=True)
        lags = []
        t0 = time.perf_counter()
        while (t := time.perf_counter() - t0) < 1.0:
            fr = d.get(d.frame_for(t))
            lags.append(math.floor(t * FPS) - index_of(fr.image))
            time.sleep(1 / 60)
        assert np.percentile(lags[5:], 90) <= 1 and min(lags) >= -1


def test_truncated_file_keeps_the_last_good_frame(video, tmp_path):
    data = video.read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(data[: len(data) // 2])
    with VideoDecoder(cut) as d:
        good = d.get(10, wait=True)
        assert index_of(good.image) == 10 and d.error is None
        fr = d.get(290, wait=True)
        assert d.error is not None and "truncated" in d.error and "cut.mp4" in d.error
        assert fr is not None and fr.index < 290 and index_of(fr.image) == fr.index  # the last good frame, intact
        assert d.get(295, wait=True).index == fr.index


def test_unreadable_files_are_clear_errors(video, tmp_path):
    with pytest.raises(InputError, match="not found"):
        VideoDecoder(tmp_path / "absent.mp4")
    junk = tmp_path / "junk.avi"
    junk.write_bytes(b"RIFF\0\0\0\0AVI garbage" * 40)
    with pytest.raises(InputError, match="junk.avi"):
        VideoDecoder(junk)
    head = tmp_path / "head.mp4"
    head.write_bytes(video.read_bytes()[:2000])
    with pytest.raises(InputError, match="head.mp4"):
        VideoDecoder(head)
    assert is_video_file("a/B.AVI") and not is_video_file("a.png")


def test_book_waterfall_avi(shared):
    """The CD's uncompressed DIB AVI: decoded top row first (the book flips its bottom-up rows by hand)."""
    from kinema.audio import load_sound

    path = shared("book", "cd", "Chap14", "Data", "waterfall.avi")
    with VideoDecoder(path) as d:
        assert d.info.width > 0 and d.info.frames > 1
        a, b = d.get(0, wait=True).image, d.get(1, wait=True).image  # (its frame 9 repeats frame 0: a seamless loop)
        assert a.shape == (d.info.height, d.info.width, 4) and (a[..., 3] == 255).all() and not np.array_equal(a, b)
    assert load_sound(path.with_name("waterfall.wav")).duration > 0.5


@pytest.mark.parametrize("name, codec", [("vp9.webm", "libvpx-vp9"), ("mpeg4.avi", "mpeg4"), ("raw.avi", "rawvideo"),
                                         ("h264.mkv", "libx264")])
def test_other_codecs_and_containers_seek_and_loop(tmp_path, name, codec):
    """Any codec FFmpeg reads; WebM seeks land after the asked time, so the decoder aims earlier."""
    p = make_video(tmp_path / name, frames=90, fps=FPS, codec=codec)
    with VideoDecoder(p) as d:
        assert d.frames == 90
        for k in list(range(0, 200, 7)) + [50, 10, 170, 89, 0, 45, 44, 80, 2]:
            fr = d.get(d.frame_for(k / FPS + 0.01), wait=True)
            assert abs(index_of(fr.image) - k % 90) <= 1, (name, k)


# -- found by the format fuzz (tests/fuzz/formats.py)


def test_undecodable_first_frame_shows_the_next_one(tmp_path):
    # a damaged first VOP header: FFmpeg decodes frames 1..5 only, and the decoder waited 10 s for
    # frame 0 before failing with "no frame within 10 s"
    from tests.fuzz.formats import make_video as tiny_video

    data = bytearray(tiny_video("mpeg4", "mp4"))
    vop = data.index(b"\x00\x00\x01\xb6") + 4
    data[vop] = 0x7F
    p = tmp_path / "first_damaged.mp4"
    p.write_bytes(bytes(data))
    t0 = time.monotonic()
    with VideoDecoder(p, loop=False) as dec:
        frames = [dec.get(k, wait=True, timeout=2.0) for k in range(dec.frames)]
    assert time.monotonic() - t0 < 3.0
    assert [f.index for f in frames] == list(range(len(frames))) and len(frames) == 6
    np.testing.assert_array_equal(frames[0].image, frames[1].image)  # frame 1 stands in for frame 0


def test_metadata_that_is_not_utf8_opens(tmp_path):
    # PyAV decoded the container's tags as strict UTF-8: UnicodeDecodeError out of av.open
    import io

    import av

    buf = io.BytesIO()
    with av.open(buf, "w", format="mp4") as out:
        out.metadata["title"] = "TITLEZZ"
        st = out.add_stream("mpeg4", rate=10)
        st.width = st.height = 16
        st.pix_fmt = "yuv420p"
        for i in range(3):
            for packet in st.encode(av.VideoFrame.from_ndarray(np.full((16, 16, 3), 60 * i, np.uint8), format="rgb24")):
                out.mux(packet)
        for packet in st.encode():
            out.mux(packet)
    p = tmp_path / "tags.mp4"
    p.write_bytes(buf.getvalue().replace(b"TITLEZZ", b"TITLE\xff\xfe"))
    with VideoDecoder(p, loop=False) as dec:
        assert dec.get(2, wait=True).image.shape == (16, 16, 4)


def test_frame_of_another_size_than_the_stream_is_damage(tmp_path):
    # a VP8 key frame whose own header says 16x149 in a WebM stream of 16x16: the decoder handed
    # (149, 16, 4) frames to a texture made at 16x16
    import struct

    from tests.fuzz.formats import make_video as tiny_video

    data = bytearray(tiny_video("libvpx", "webm"))
    key = data.index(b"\x9d\x01\x2a") + 3  # VP8 key frame start code, then width and height (14 bits each)
    assert struct.unpack_from("<HH", data, key) == (16, 16)
    struct.pack_into("<H", data, key + 2, 149)
    p = tmp_path / "resized.webm"
    p.write_bytes(bytes(data))
    with pytest.raises(InputError, match=r"frame 0 is 16x149, the video is 16x16"):
        VideoDecoder(p, loop=False)


def test_unknown_video_codec_is_an_input_error(tmp_path):
    # a WebM whose CodecID is not one FFmpeg knows: the stream has no codec context, and reading
    # its width raised AttributeError
    from tests.fuzz.formats import make_video as tiny_video

    p = tmp_path / "unknown.webm"
    p.write_bytes(tiny_video("libvpx", "webm").replace(b"V_VP8", b"V_ZZ8"))
    with pytest.raises(InputError, match="codec cannot be decoded") as ei:
        VideoDecoder(p)
    assert ei.value.path == p
