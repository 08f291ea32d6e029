"""Video and image writers (GL-free): MP4 decodes to the frames written, GIF timing, contact sheets."""

from __future__ import annotations

import numpy as np
import pytest

from kinema.errors import InputError
from kinema.render.video import VideoWriter, contact_sheet, output_kind, write_image, write_video


def frames(n, w=64, h=48):
    out = []
    for i in range(n):
        f = np.zeros((h, w, 3), np.uint8)
        f[:, : (i + 1) * w // n] = (200, 40, 40)  # a bar growing to the right
        out.append(f)
    return out


def test_mp4_decodes_to_the_frames_written():
    import av  # a dependency of kinema: it imports or the test fails
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        path = write_video(Path(d) / "v.mp4", frames(7), fps=12)
        with av.open(str(path)) as f:
            stream = f.streams.video[0]
            assert stream.codec_context.name == "h264" and float(stream.average_rate) == pytest.approx(12)
            got = [fr.to_ndarray(format="rgb24") for fr in f.decode(video=0)]
    assert len(got) == 7 and got[0].shape == (48, 64, 3)
    for a, b in zip(got, frames(7)):
        assert np.abs(a.astype(int) - b).mean() < 6  # lossy, but the same pictures


def test_gif_frames_and_delay(tmp_path):
    from PIL import Image

    path = write_video(tmp_path / "v.gif", frames(5), fps=10)
    with Image.open(path) as im:
        assert im.n_frames == 5 and im.size == (64, 48) and im.info["duration"] == 100 and im.info.get("loop") == 0


def test_writer_errors_and_cleanup(tmp_path):
    with pytest.raises(InputError):
        VideoWriter(tmp_path / "odd.mp4", 30, (63, 48))
    with pytest.raises(InputError):
        VideoWriter(tmp_path / "v.avi", 30, (64, 48))
    with pytest.raises(InputError):
        VideoWriter(tmp_path / "v.mp4", 0, (64, 48))
    path = tmp_path / "half.mp4"
    with pytest.raises(RuntimeError):
        with VideoWriter(path, 10, (64, 48)) as w:
            w.write(frames(1)[0])
            raise RuntimeError("interrupted")
    assert not path.exists()  # no half-written file left behind
    with VideoWriter(tmp_path / "v.mp4", 10, (64, 48)) as w, pytest.raises(ValueError):
        w.write(np.zeros((10, 10, 3), np.uint8))


def test_output_kind():
    assert output_kind("a.MP4") == "video" and output_kind("a.gif") == "video" and output_kind("x/a.png") == "image"
    with pytest.raises(InputError):
        output_kind("a.txt")


def test_contact_sheet_layout_and_labels(tmp_path):
    pics = frames(6)
    sheet = contact_sheet(pics, [f"t{i}" for i in range(6)], cols=3, pad=4)
    assert sheet.shape == (2 * (48 + 18) + 3 * 4, 3 * 64 + 4 * 4, 3)
    np.testing.assert_array_equal(sheet[4 : 4 + 48, 4 : 4 + 64], pics[0])  # first tile unscaled at its place
    np.testing.assert_array_equal(sheet[4 + 48 + 18 + 4 :][:48, 4 + 2 * (64 + 4) :][:, :64], pics[5])
    big = contact_sheet([np.zeros((480, 640, 3), np.uint8)] * 12, max_width=1600)
    assert big.shape[1] <= 1600
    p = write_image(tmp_path / "s.png", sheet)
    from PIL import Image

    assert Image.open(p).size == (sheet.shape[1], sheet.shape[0])
