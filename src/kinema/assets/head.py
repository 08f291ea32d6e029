"""A procedural stand-in head with the book's face targets, for demos without the CD's ``faces.x``.

A UV sphere (front towards -Z, the D3D camera's side) whose morph targets move soft regions the way
the CD's meshes do: ``aaa`` drops the jaw, ``eee``/``iii`` widen the mouth, ``ooo``/``uuu`` round
and push it forward, ``fff`` tucks the lower lip, ``consonant`` parts the lips a little, ``blink``
closes the eye bands and ``smile`` lifts the mouth corners. Names as in ``faces.x`` (minus
``neutral``, the base), deltas in the base's vertex order.
"""

from __future__ import annotations

import numpy as np

from ..scene import Material, Mesh

__all__ = ["head", "HEAD_TARGETS"]

HEAD_TARGETS = ("aaa", "eee", "iii", "ooo", "uuu", "fff", "consonant", "blink", "smile")


def _skin_image(size: int = 128) -> np.ndarray:
    y, x = np.mgrid[0:size, 0:size].astype(np.float64) / size
    base = np.stack([225 - 20 * y, 180 - 25 * y, 150 - 20 * y], axis=-1)
    # eyes and mouth painted on (u around the head, v from top): front is u = 0.75
    for ex in (0.70, 0.80):
        base[(np.hypot((x - ex) * 2.0, y - 0.42) < 0.035)] = (40, 40, 60)
    lips = (np.abs(x - 0.75) < 0.06) & (np.abs(y - 0.66) < 0.012)
    base[lips] = (150, 50, 50)
    img = np.concatenate([base, np.full((size, size, 1), 255.0)], axis=2)
    return np.clip(img, 0, 255).astype(np.uint8)


def head(rings: int = 28, segments: int = 40, radius: float = 1.0) -> Mesh:
    """The stand-in head mesh with :data:`HEAD_TARGETS` as morph targets."""
    v = np.linspace(0.0, 1.0, rings + 1)
    u = np.linspace(0.0, 1.0, segments + 1)
    uu, vv = np.meshgrid(u, v)
    theta = uu * 2 * np.pi  # around Y
    phi = vv * np.pi  # from the top
    p = np.stack([np.sin(phi) * np.cos(theta), np.cos(phi) * 1.15, np.sin(phi) * np.sin(theta)], axis=-1).reshape(-1, 3) * radius
    n = p / np.linalg.norm(p, axis=1, keepdims=True).clip(1e-9)
    uvs = np.stack([uu.ravel(), vv.ravel()], axis=1)
    faces = []
    w = segments + 1
    for r in range(rings):
        for c in range(segments):
            i = r * w + c
            faces.append([i, i + 1, i + w + 1, i + w])
    faces = np.array(faces, np.int32)

    def region(center: tuple[float, float, float], size: float) -> np.ndarray:
        d = np.linalg.norm(p - np.asarray(center) * radius, axis=1) / (size * radius)
        return np.clip(1.0 - d * d, 0.0, 1.0) ** 2

    mouth = np.array([0.0, -0.55, -0.83])
    below = (p[:, 1] < mouth[1] * radius + 0.02).astype(np.float64)
    above = 1.0 - below
    m = region(tuple(mouth), 0.55)
    x = p[:, 0]
    deltas = {
        "aaa": np.stack([0 * x, -0.35 * m * below, 0.05 * m * below], 1),
        "eee": np.stack([0.18 * x * m, -0.08 * m * below, 0 * x], 1),
        "iii": np.stack([0.12 * x * m, -0.12 * m * below, 0 * x], 1),
        "ooo": np.stack([-0.35 * x * m, -0.15 * m * below, -0.12 * m], 1),
        "uuu": np.stack([-0.45 * x * m, -0.05 * m * below, -0.18 * m], 1),
        "fff": np.stack([0 * x, 0.06 * m * below, 0.08 * m * below], 1),
        "consonant": np.stack([0 * x, -0.05 * m * below + 0.02 * m * above, 0 * x], 1),
        "smile": np.stack([0.1 * x * m, 0.12 * np.abs(x) * m * 2.0, 0 * x], 1),
    }
    eyes = region((0.3, 0.25, -0.92), 0.22) + region((-0.3, 0.25, -0.92), 0.22)
    deltas["blink"] = np.stack([0 * x, -0.08 * eyes, 0 * x], 1)
    d = np.stack([deltas[k] for k in HEAD_TARGETS]).astype(np.float32)
    mat = Material("HeadSkin", (1, 1, 1, 1), texture="builtin_head.png", image=_skin_image())
    return Mesh("neutral", p, np.full(len(faces), 4), faces.reshape(-1), None, [mat], normals=n, uvs=uvs,
                morph_deltas=d, morph_names=list(HEAD_TARGETS))
