"""Helpers the morphing demos (chapters 8-10) share: CD meshes as morph targets, built-in stand-ins, a backdrop."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..scene import Camera, Material, Mesh, Scene, with_targets
from . import book_file

__all__ = ["cd_morph_mesh", "uv_sphere", "wave_grid", "backdrop", "lit_by_itself", "triangle_wave", "load_cd"]


def load_cd(data_dir: Path | None, chapter: int, name: str) -> Scene | None:
    """A CD file as a scene, or ``None`` when the book data is not there."""
    p = book_file(data_dir, chapter, name)
    if p is None:
        return None
    from .. import load

    return load(p)


def cd_morph_mesh(data_dir: Path | None, chapter: int, base: str, targets: list[str]) -> tuple[Mesh, Scene] | None:
    """The first mesh of ``base`` carrying the first meshes of ``targets`` as morph targets (CD files)."""
    sb = load_cd(data_dir, chapter, base)
    ts = [load_cd(data_dir, chapter, t) for t in targets]
    if sb is None or any(t is None for t in ts) or not sb.meshes:
        return None
    names = [Path(t).stem for t in targets]
    mesh = with_targets(sb.meshes[0], [t.meshes[0] for t in ts if t is not None], names, context=f"Chap{chapter:02d}/{base}")
    sb.meshes[0] = mesh
    return mesh, sb


def uv_sphere(name: str, n_lat: int = 16, n_lon: int = 24, radius: float = 1.0, color=(0.8, 0.8, 0.8, 1.0)) -> Mesh:
    """A latitude-longitude sphere (clockwise front faces seen from outside, the .X convention)."""
    lat = np.linspace(0, math.pi, n_lat + 1)
    lon = np.linspace(0, 2 * math.pi, n_lon + 1)
    th, ph = np.meshgrid(lat, lon, indexing="ij")
    p = np.stack([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)], axis=-1).reshape(-1, 3) * radius
    uv = np.stack([ph / (2 * math.pi), th / math.pi], axis=-1).reshape(-1, 2)
    idx = np.arange((n_lat + 1) * (n_lon + 1)).reshape(n_lat + 1, n_lon + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    tris = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([b, d, c], -1).reshape(-1, 3)])
    from ..scene import vertex_normals

    n = vertex_normals(p, tris)
    if np.mean(np.sum(n * p, axis=1)) < 0:  # make the normals point outwards
        tris = tris[:, ::-1]
        n = vertex_normals(p, tris)
    return Mesh(name, p, np.full(len(tris), 3), tris.reshape(-1), None, [Material(name + "-mat", diffuse=color)], None, n, None, uv)


def wave_grid(name: str, size: float, n: int, phase: float, height: float, color=(0.2, 0.45, 0.8, 1.0)) -> Mesh:
    """An ``n x n`` grid of half-width ``size`` in the XZ plane with sine waves of ``height``."""
    x = np.linspace(-size, size, n)
    gx, gz = np.meshgrid(x, x, indexing="ij")
    gy = height * np.sin(gx / size * 3 * math.pi + phase) * np.cos(gz / size * 2 * math.pi - phase)
    p = np.stack([gx, gy, gz], -1).reshape(-1, 3)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    tris = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)])
    from ..scene import vertex_normals

    nrm = vertex_normals(p, tris)
    if np.mean(nrm[:, 1]) < 0:
        tris = tris[:, ::-1]
        nrm = vertex_normals(p, tris)
    uv = np.stack([gx, gz], -1).reshape(-1, 2) / (2 * size) + 0.5
    return Mesh(name, p, np.full(len(tris), 3), tris.reshape(-1), None, [Material(name + "-mat", diffuse=color)], None, nrm, None, uv)


def lit_by_itself(mesh: Mesh) -> Mesh:
    """A copy whose materials show their texture unlit (emissive white, no diffuse): skies, backdrops."""
    mats = [dataclasses.replace(m, diffuse=np.array([0.0, 0.0, 0.0, 1.0]), emissive=np.ones(3)) for m in mesh.material_list()]
    return dataclasses.replace(mesh, materials=mats)


def backdrop(camera: Camera, image: NDArray[np.uint8] | None, texture_path: Path | None, aspect: float = 4 / 3) -> Mesh:
    """A picture filling the view behind everything (the book's pre-transformed backdrop quad), in world space."""
    view_dir = camera.target - camera.eye
    view_dir = view_dir / np.linalg.norm(view_dir)
    right = np.cross(camera.up, view_dir)
    right /= np.linalg.norm(right)
    up = np.cross(view_dir, right)
    dist = camera.far * 0.9
    h = math.tan(camera.fov_y / 2) * dist * 1.02
    w = h * aspect
    c = camera.eye + view_dir * dist
    p = np.array([c - right * w + up * h, c + right * w + up * h, c + right * w - up * h, c - right * w - up * h])
    mat = Material("backdrop", diffuse=[0, 0, 0, 1], emissive=[1, 1, 1], texture=texture_path.name if texture_path else None,
                   texture_path=texture_path, image=image)
    return Mesh("backdrop", p, [4], [0, 1, 2, 3], None, [mat], None, np.tile(-view_dir, (4, 1)), None,
                np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]))


def triangle_wave(t_ms: float, period_ms: float, half_ms: float) -> float:
    """The book demos' ping-pong weight: ``f = (t % period) / half``, ``f`` if ``f <= 1`` else ``2 - f``."""
    f = (t_ms % period_ms) / half_ms
    return f if f <= 1.0 else 2.0 - f
