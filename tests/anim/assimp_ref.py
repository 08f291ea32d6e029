"""An independent pose evaluator for Assimp's JSON export (``assimp export F out.json -fassjson``).

Assimp is right-handed with column vectors: a node's ``transformation`` is ``A`` (row-major
16 floats) with ``global = parent_global · A``; a channel replaces it by ``T·R·S`` of its keys
(quaternions ``w, x, y, z``); a skinned vertex is ``Σ w · G_bone · offset · v``. A file (kinema)
point is ``(x, y, -z)`` of Assimp's and a file matrix is ``S·Aᵀ·S`` with ``S = diag(1, 1, -1, 1)``.
This module shares no code with kinema.
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

S = np.diag([1.0, 1.0, -1.0, 1.0])


def export(exe: str, src: Path, dst: Path) -> dict:
    """Export ``src`` to JSON; meshes of >= 65535 vertices are re-exported joined (-jiv)."""
    subprocess.run([exe, "export", str(src), str(dst), "-fassjson"], check=True, capture_output=True)
    data = json.loads(dst.read_text())
    if any(len(m["vertices"]) // 3 >= 65535 for m in data.get("meshes", [])):
        subprocess.run([exe, "export", str(src), str(dst), "-fassjson", "-jiv"], check=True, capture_output=True)
        data = json.loads(dst.read_text())
    return data


def _m(v) -> np.ndarray:
    return np.asarray(v, dtype=float).reshape(4, 4)


def _quat_matrix(w, x, y, z) -> np.ndarray:
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _interp(keys, t, kind):
    times = np.array([k[0] for k in keys], dtype=float)
    vals = np.array([k[1] for k in keys], dtype=float)
    if t <= times[0]:
        return vals[0]
    if t >= times[-1]:
        return vals[-1]
    i = int(np.searchsorted(times, t, side="right") - 1)
    s = (t - times[i]) / (times[i + 1] - times[i])
    a, b = vals[i], vals[i + 1]
    if kind == "vec":
        return a + s * (b - a)
    d = float(np.dot(a, b))
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        q = a + s * (b - a)
    else:
        th = np.arccos(d)
        q = (np.sin((1 - s) * th) * a + np.sin(s * th) * b) / np.sin(th)
    return q / np.linalg.norm(q)


@dataclass
class Reference:
    data: dict
    names: list[str] = field(default_factory=list)
    parents: list[int] = field(default_factory=list)
    local: list[np.ndarray] = field(default_factory=list)
    meshes_of: list[list[int]] = field(default_factory=list)

    def __post_init__(self) -> None:
        def walk(node, parent):
            i = len(self.names)
            self.names.append(node["name"])
            self.parents.append(parent)
            self.local.append(_m(node["transformation"]))
            self.meshes_of.append(list(node.get("meshes", [])))
            for c in node.get("children", []):
                walk(c, i)

        walk(self.data["rootnode"], -1)

    def broken_nodes(self, anim: int = 0) -> set[str]:
        """Nodes (and their descendants) whose channel Assimp could not represent.

        Assimp's .X importer splits matrix keys into scale/rotation/translation with positive
        scales, so a mirroring key (negative determinant) becomes a non-unit "quaternion".
        Such keys are detectable (``| |q| - 1 | > 1e-3``) and cannot be trusted.
        """
        if not self.animations:
            return set()
        bad = set()
        for ch in self.animations[anim]["channels"]:
            for _, q in ch.get("rotationkeys", []):
                if abs(np.linalg.norm(q) - 1.0) > 1e-3:
                    bad.add(ch["name"])
                    break
        out = set()
        flagged = [False] * len(self.names)
        for i, (n, p) in enumerate(zip(self.names, self.parents)):
            flagged[i] = n in bad or (p >= 0 and flagged[p])
            if flagged[i]:
                out.add(n)
        return out

    @property
    def animations(self) -> list[dict]:
        return self.data.get("animations", [])

    def key_times(self, anim: int = 0) -> np.ndarray:
        a = self.animations[anim]
        ts = {k[0] for ch in a["channels"] for kind in ("positionkeys", "rotationkeys", "scalingkeys") for k in ch.get(kind, [])}
        return np.array(sorted(ts))

    def globals(self, t: float | None, anim: int = 0, milkshape_positions: bool = False) -> list[np.ndarray]:
        """Global matrices at ``t`` (``None``: the node transforms as loaded).

        ``milkshape_positions``: Assimp's MS3D importer stores position keys as ``t_bind + t_key``;
        the MilkShape viewer (``matLocal = matLocalSkeleton · matAnimate``) uses
        ``t_bind + R_bind · t_key``. With this flag the keys are re-read that way, using the node's
        own bind transform from the export.
        """
        local = [m.copy() for m in self.local]
        if t is not None and self.animations:
            for ch in self.animations[anim]["channels"]:
                if ch["name"] not in self.names:
                    continue
                i = self.names.index(ch["name"])
                m = np.eye(4)
                if ch.get("scalingkeys"):
                    m = np.diag(list(_interp(ch["scalingkeys"], t, "vec")) + [1.0])
                if ch.get("rotationkeys"):
                    r = np.eye(4)
                    r[:3, :3] = _quat_matrix(*_interp(ch["rotationkeys"], t, "quat"))
                    m = r @ m
                if ch.get("positionkeys"):
                    tr = np.eye(4)
                    tr[:3, 3] = _interp(ch["positionkeys"], t, "vec")
                    if milkshape_positions:
                        bind = self.local[i]
                        tr[:3, 3] = bind[:3, 3] + bind[:3, :3] @ (tr[:3, 3] - bind[:3, 3])
                    m = tr @ m
                local[i] = m
        out: list[np.ndarray] = []
        for i, p in enumerate(self.parents):
            out.append(local[i] if p < 0 else out[p] @ local[i])
        return out

    def file_matrices(self, t: float | None, anim: int = 0, **kw: bool) -> dict[str, np.ndarray]:
        """Combined matrices in the file's row-vector LH convention, by (unique) node name."""
        g = self.globals(t, anim, **kw)
        counts: dict[str, int] = {}
        for n in self.names:
            counts[n] = counts.get(n, 0) + 1
        return {n: S @ g[i].T @ S for i, n in enumerate(self.names) if n and counts[n] == 1}

    def skinned(self, t: float | None, anim: int = 0, **kw: bool) -> tuple[np.ndarray, np.ndarray]:
        """``(stored, posed, trusted)`` vertices of every mesh, concatenated, in file space.

        ``trusted`` is False for vertices moved by a :meth:`broken_nodes` node.
        """
        g = self.globals(t, anim, **kw)
        owner = {}
        for i, ms in enumerate(self.meshes_of):
            for m in ms:
                owner[m] = i
        binds, poses, trusted = [], [], []
        broken = self.broken_nodes(anim) if t is not None else set()
        for mi, mesh in enumerate(self.data.get("meshes", [])):
            v = np.asarray(mesh["vertices"], dtype=float).reshape(-1, 3)
            vh = np.c_[v, np.ones(len(v))]
            ok = np.ones(len(v), dtype=bool)
            if mesh.get("bones"):
                out = np.zeros((len(v), 4))
                for b in mesh["bones"]:
                    # a bone naming no node: offset alone (what the book does, spec T18)
                    G = g[self.names.index(b["name"])] if b["name"] in self.names else np.eye(4)
                    M = G @ _m(b["offsetmatrix"])
                    w = np.asarray(b["weights"], dtype=float).reshape(-1, 2)
                    ids = w[:, 0].astype(int)
                    np.add.at(out, ids, w[:, 1:2] * (vh[ids] @ M.T))
                    if b["name"] in broken:
                        ok[ids[w[:, 1] > 0]] = False
                posed = out[:, :3]
            else:
                node = owner.get(mi, 0)
                posed = (vh @ g[node].T)[:, :3]
                ok[:] = self.names[node] not in broken
            flip = np.array([1.0, 1.0, -1.0])
            binds.append(v * flip)  # as stored: matches kinema's mesh positions
            poses.append(posed * flip)
            trusted.append(ok)
        return np.concatenate(binds), np.concatenate(poses), np.concatenate(trusted)
