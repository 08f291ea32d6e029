"""Procedural props: a checkered ground plane and a textured crate, textures generated in code."""

from __future__ import annotations

import numpy as np

from ..math import mat4
from ..scene import FrameHierarchy, Material, Mesh, Scene

__all__ = ["ground", "crate", "checker_image", "crate_image"]


def checker_image(size: int = 256, tiles: int = 8, a=(200, 200, 190), b=(90, 110, 80)) -> np.ndarray:
    """RGBA checkerboard ``(size, size, 4)`` uint8."""
    y, x = np.mgrid[0:size, 0:size]
    cell = ((x * tiles // size) + (y * tiles // size)) % 2
    img = np.where(cell[..., None] == 0, np.array(a, np.uint8), np.array(b, np.uint8))
    return np.concatenate([img, np.full((size, size, 1), 255, np.uint8)], axis=2).astype(np.uint8)


def crate_image(size: int = 128) -> np.ndarray:
    """RGBA wooden-crate texture: planks with a dark frame and a diagonal brace."""
    y, x = np.mgrid[0:size, 0:size].astype(np.float64) / size
    grain = 0.5 + 0.5 * np.sin(40 * y + 3 * np.sin(9 * x))
    base = np.stack([150 + 40 * grain, 100 + 30 * grain, 50 + 15 * grain], axis=-1)
    border = (x < 0.1) | (x > 0.9) | (y < 0.1) | (y > 0.9) | (np.abs(x - y) < 0.06)
    plank_gap = (np.abs((y * 4) % 1.0) < 0.04)
    base[border] *= 0.55
    base[plank_gap & ~border] *= 0.7
    img = np.concatenate([base, np.full((size, size, 1), 255.0)], axis=2)
    return np.clip(img, 0, 255).astype(np.uint8)


def ground(size: float = 10.0, tiles: int = 8) -> Scene:
    """A square ground plane at y = 0, facing +Y, one quad per tile, checker-textured."""
    n = tiles + 1
    g = np.linspace(-size / 2, size / 2, n)
    xx, zz = np.meshgrid(g, g)
    positions = np.stack([xx.ravel(), np.zeros(n * n), zz.ravel()], axis=1)
    uvs = np.stack([(xx.ravel() + size / 2) / size * tiles / 8 * 8 / tiles, (zz.ravel() + size / 2) / size], axis=1)
    faces = []
    for r in range(tiles):
        for c in range(tiles):
            i = r * n + c
            # Clockwise seen from above (+Y) in left-handed space: front face up.
            faces.append([i, i + n, i + n + 1, i + 1])
    normals = np.tile([0.0, 1.0, 0.0], (n * n, 1))
    mat = Material("Ground", (1, 1, 1, 1), 0.0, (0, 0, 0), (0, 0, 0), texture="ground_checker.png", image=checker_image(tiles=tiles))
    mesh = Mesh("Ground", positions, np.full(len(faces), 4), np.concatenate(faces), None, [mat], frame=0, normals=normals, uvs=uvs)
    frames = FrameHierarchy(["Ground"], np.array([-1]), mat4.identity()[None])
    return Scene(frames, [mesh], name="builtin-ground")


def crate(size: float = 0.6, position=(1.2, 0.0, 0.6)) -> Scene:
    """A textured cube resting on the ground (24 vertices: each face its own uvs and normal)."""
    h = size / 2
    dirs = [  # normal, u axis, v axis
        ((0, 0, -1), (1, 0, 0), (0, -1, 0)),
        ((0, 0, 1), (-1, 0, 0), (0, -1, 0)),
        ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
        ((-1, 0, 0), (0, 0, -1), (0, -1, 0)),
        ((0, 1, 0), (1, 0, 0), (0, 0, 1)),
        ((0, -1, 0), (1, 0, 0), (0, 0, -1)),
    ]
    pos, nrm, uv, faces = [], [], [], []
    for k, (n, u, v) in enumerate(dirs):
        n, u, v = np.array(n, float), np.array(u, float), np.array(v, float)
        corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
        for cu, cv in corners:
            pos.append(h * (n + cu * u + cv * v) + np.array([0.0, h, 0.0]))
            nrm.append(n)
            uv.append(((cu + 1) / 2, (cv + 1) / 2))
        f = [4 * k + i for i in range(4)]
        p = np.array(pos[-4:])
        if np.dot(np.cross(p[1] - p[0], p[2] - p[0]), n) < 0:
            f = f[::-1]
        faces.append(f)
    mat = Material("Crate", (1, 1, 1, 1), 30.0, (0.2, 0.2, 0.2), (0, 0, 0), texture="crate.png", image=crate_image())
    mesh = Mesh("Crate", np.array(pos), np.full(6, 4), np.concatenate(faces), None, [mat], frame=0, normals=np.array(nrm), uvs=np.array(uv))
    frames = FrameHierarchy(["Crate"], np.array([-1]), mat4.translation(np.array(position, float))[None])
    return Scene(frames, [mesh], name="builtin-crate")
