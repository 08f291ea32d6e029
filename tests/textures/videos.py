"""Test videos whose frame k is filled with a colour encoding k (three base-7 digits, 42 apart)."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np

STEP = 42


def colour(k: int) -> tuple[int, int, int]:
    return ((k % 7) * STEP, (k // 7 % 7) * STEP, (k // 49 % 7) * STEP)


def index_of(img: np.ndarray) -> int:
    """The k a frame (or a patch of one) encodes."""
    r, g, b = (int(round(float(np.median(img[..., c])) / STEP)) for c in range(3))
    return r + 7 * g + 49 * b


def make_video(path: Path, frames: int = 300, fps: int = 30, size=(64, 48), codec: str = "libx264", faststart: bool = True,
               gop: int = 30) -> Path:
    import av

    w, h = size
    opts = {"movflags": "+faststart"} if faststart and path.suffix == ".mp4" else {}
    with av.open(str(path), "w", options=opts) as c:
        st = c.add_stream(codec, rate=Fraction(fps))
        st.width, st.height = w, h
        st.pix_fmt = "yuv420p" if codec != "rawvideo" else "bgr24"
        if codec == "libx264":
            st.options = {"g": str(gop), "preset": "ultrafast", "crf": "10"}
        for k in range(frames):
            img = np.empty((h, w, 3), np.uint8)
            img[:] = colour(k)
            for p in st.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                c.mux(p)
        for p in st.encode():
            c.mux(p)
    return path


def quad(material, size: float = 1.0):
    """A square facing -Z, uv (0,0) top-left -> (1,1) bottom-right (D3D), filling the view of :func:`camera`."""
    from kinema.scene import Mesh

    h = size / 2
    p = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], float)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    return Mesh("quad", p, [4], [0, 1, 2, 3], None, [material], normals=np.tile([0.0, 0.0, -1.0], (4, 1)), uvs=uv)


def camera():
    """Looks at the quad from -Z; with fov 90° at distance 0.5 the unit quad fills the picture exactly."""
    import math

    from kinema.scene import Camera

    return Camera(eye=np.array([0.0, 0.0, -0.5]), target=np.zeros(3), fov_y=math.pi / 2, near=0.1, far=10.0)


def quadrants(n: int = 64) -> np.ndarray:
    """RGBA: red top-left, green top-right, blue bottom-left, white bottom-right."""
    img = np.zeros((n, n, 4), np.uint8)
    img[..., 3] = 255
    h = n // 2
    img[:h, :h, :3] = (255, 0, 0)
    img[:h, h:, :3] = (0, 255, 0)
    img[h:, :h, :3] = (0, 0, 255)
    img[h:, h:, :3] = (255, 255, 255)
    return img
