"""Cloth and soft bodies (chapter 13): point masses on a triangle mesh, springs on its edges.

A :class:`Cloth` holds arrays: points ``x, v, x0 (N, 3)`` (``x0`` the original positions, also the
soft-body target), ``mass, inv_mass (N,)`` (0 = pinned), springs ``(S, 2)`` with rest lengths,
stiffness ``ks``/damping ``kd`` (the book's model) and a ``kind`` (0 edge, 1 cross/bend, 2 from a
file), faces ``(F, 3)`` for wind and normals. Two solvers:

- ``"xpbd"`` (default): extended position-based dynamics with substeps (Macklin, Müller, Chentanez
  2016; Macklin et al. 2019 "small steps"). A spring of stiffness ``k`` is a distance constraint of
  compliance ``1/k`` (same static equilibrium as the book's Hooke spring; ``k = inf`` is
  inextensible), pinned points follow their targets interpolated over the substeps, collisions
  with planes, spheres, boxes and capsules keep a ``thickness`` and have static/kinetic friction,
  self-collision is optional (spatial hash), soft bodies spring back through zero-length springs of
  compliance ``1/shape_stiffness`` to their (possibly animated) target shape. Unconditionally
  stable at any step up to :data:`MAX_DT` with ``dt/substeps <= MAX_SUBSTEP``.
- ``"book"``: the book's ``SetForces`` / ``Revert`` / ``ProcessForces`` / ``ProcessCollisions`` in
  that order (spec ch12-14 §2.4–2.11), semi-implicit Euler, each step split into equal substeps
  of at most ``book_max_substep`` (the book's 10–20 ms advice).

The book's calls are also methods (:meth:`set_forces`, :meth:`process_forces`,
:meth:`process_collisions`, :meth:`revert`, :meth:`reset`, :meth:`add_spring`, :meth:`set_mass`)
for exact reproduction. Normals are rebuilt after every step (:attr:`normals`).

Units are whatever the mesh uses (the book's scenes are in centimetre-like units); gravity is an
acceleration (the book multiplies it by the mass).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..timing import FixedStep
from . import cloth_kernels as K
from .colliders import Colliders

__all__ = [
    "Cloth", "ClothConfig", "SoftBody", "MAX_DT", "BOOK_MAX_DT", "MAX_SUBSTEP", "EDGE", "CROSS", "FILE",
    "edge_pairs", "cross_pairs", "grid_mesh", "weld",
]

F64 = NDArray[np.float64]
I32 = NDArray[np.int32]

#: The largest step ``dt`` (s) a cloth accepts; a longer frame is split by :meth:`Cloth.advance`.
MAX_DT = 1.0 / 30.0
#: The largest step of the book's solver (s): it is split into substeps of ``book_max_substep``.
BOOK_MAX_DT = 0.1
#: The largest XPBD substep (s): ``dt / substeps`` must not exceed it.
MAX_SUBSTEP = 1.0 / 120.0
EDGE, CROSS, FILE = 0, 1, 2


@dataclass
class ClothConfig:
    """Step settings.

    ``damping`` (1/s, xpbd): velocities decay as ``exp(-damping t)``; ``linear_damping`` (book):
    the force ``linear_damping · v`` (negative, −0.05 in the book's demos). ``wind`` is the air's
    velocity (xpbd, with ``drag``: force ``drag · area · n (n·(wind − v))`` per face) or the book's
    wind force vector (book). ``friction`` / ``kinetic_friction`` are the static / kinetic
    coefficients of the positional friction against colliders; ``thickness`` the distance kept
    from them. With ``self_collision`` points keep ``self_distance`` apart (0: the median edge rest
    length, so that no point of one layer slips between the points of another).
    """

    solver: str = "xpbd"
    dt: float = 1.0 / 60.0
    substeps: int = 8
    iterations: int = 2
    gravity: tuple[float, float, float] = (0.0, -9.81, 0.0)
    damping: float = 0.1
    linear_damping: float = -0.05
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)
    drag: float = 0.0
    thickness: float = 0.01
    friction: float = 0.5
    kinetic_friction: float = 0.3
    self_collision: bool = False
    self_distance: float = 0.0
    book_max_substep: float = 0.02
    max_steps_per_advance: int = 8

    def validate(self) -> None:
        if self.solver not in ("xpbd", "book"):
            raise InputError(f"cloth solver {self.solver!r}", expected="'xpbd' or 'book'")
        top = MAX_DT if self.solver == "xpbd" else BOOK_MAX_DT
        if not (0 < self.dt <= top + 1e-12):
            raise InputError(f"cloth step dt={self.dt} out of range", expected=f"0 < dt <= {top:.6g} s ({self.solver} solver)")
        if self.substeps < 1 or self.iterations < 1:
            raise InputError("substeps and iterations must be >= 1")
        if self.solver == "xpbd" and self.dt / self.substeps > MAX_SUBSTEP + 1e-12:
            raise InputError(f"substep dt/substeps = {self.dt / self.substeps:.6g} s is too large",
                             expected=f"<= {MAX_SUBSTEP:.6g} s (use more substeps)")
        if not self.book_max_substep > 0:
            raise InputError("book_max_substep must be > 0")
        if self.damping < 0 or self.thickness < 0 or self.friction < 0 or self.kinetic_friction < 0:
            raise InputError("damping, thickness and friction must be >= 0")


# -- topology ------------------------------------------------------------------------------------
def _unique_pairs(a: NDArray, b: NDArray, n: int) -> I32:
    """Pairs ``(a, b)`` without self pairs or duplicates in either orientation, first occurrence kept, in order."""
    a = np.asarray(a, np.int64)
    b = np.asarray(b, np.int64)
    ok = a != b
    a, b = a[ok], b[ok]
    key = np.minimum(a, b) * n + np.maximum(a, b)
    _, first = np.unique(key, return_index=True)
    first.sort()
    return np.stack([a[first], b[first]], axis=1).astype(np.int32)


def edge_pairs(faces: ArrayLike, n_points: int) -> I32:
    """The book's edge springs: per face ``(v1,v2), (v2,v3), (v3,v1)``, duplicates rejected (CD AddSpring)."""
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    a = np.stack([f[:, 0], f[:, 1], f[:, 2]], axis=1).reshape(-1)
    b = np.stack([f[:, 1], f[:, 2], f[:, 0]], axis=1).reshape(-1)
    return _unique_pairs(a, b, n_points)


def cross_pairs(faces: ArrayLike, n_points: int) -> I32:
    """For each interior edge, the two vertices opposite it in its two triangles (the book's Fig. 13.5
    "crease repellent" springs: shear across quad diagonals, bending across the other edges)."""
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    if len(f) == 0:
        return np.zeros((0, 2), np.int32)
    e0 = np.concatenate([f[:, 0], f[:, 1], f[:, 2]])
    e1 = np.concatenate([f[:, 1], f[:, 2], f[:, 0]])
    opp = np.concatenate([f[:, 2], f[:, 0], f[:, 1]])
    key = np.minimum(e0, e1) * n_points + np.maximum(e0, e1)
    order = np.argsort(key, kind="stable")
    ks, os_ = key[order], opp[order]
    same = ks[1:] == ks[:-1]
    a, b = os_[:-1][same], os_[1:][same]
    pairs = _unique_pairs(a, b, n_points)
    edges = edge_pairs(f, n_points)
    ekey = np.minimum(edges[:, 0], edges[:, 1]).astype(np.int64) * n_points + np.maximum(edges[:, 0], edges[:, 1])
    pkey = np.minimum(pairs[:, 0], pairs[:, 1]).astype(np.int64) * n_points + np.maximum(pairs[:, 0], pairs[:, 1])
    return pairs[~np.isin(pkey, ekey)]


def grid_mesh(nx: int, ny: int, size: tuple[float, float] = (1.0, 1.0), *, plane: str = "xz") -> tuple[F64, I32]:
    """A ``nx × ny``-quad grid, two triangles per quad: ``(positions ((nx+1)(ny+1), 3), faces (2 nx ny, 3))``.

    ``plane`` "xz" lies flat at y = 0 (rows along +z), "xy" hangs in the xy plane (row 0 at y = 0,
    rows going down −y)."""
    if nx < 1 or ny < 1:
        raise InputError(f"grid needs at least 1×1 quads, got {nx}×{ny}")
    u = np.linspace(0.0, size[0], nx + 1)
    w = np.linspace(0.0, size[1], ny + 1)
    uu, ww = np.meshgrid(u, w)  # row j, column i
    z = np.zeros_like(uu)
    pos = np.stack([uu, z, ww], -1) if plane == "xz" else np.stack([uu, -ww, z], -1)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    faces = np.stack([np.stack([a, b, c], -1), np.stack([a, c, d], -1)], 2).reshape(-1, 3)
    return pos.reshape(-1, 3).astype(np.float64), faces.astype(np.int32)


def weld(positions: ArrayLike, tolerance: float = 1e-6) -> tuple[F64, I32]:
    """Merge vertices closer than ``tolerance`` (grid-snapped): ``(points (P, 3), vertex → point map (V,))``.

    .X meshes split vertices at uv/normal seams; without welding no spring crosses a seam and the
    cloth tears apart there."""
    p = np.asarray(positions, np.float64).reshape(-1, 3)
    if len(p) == 0:
        return p.copy(), np.zeros(0, np.int32)
    q = np.round(p / max(tolerance, 1e-12)).astype(np.int64)
    _, first, inverse = np.unique(q, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # points in first-occurrence order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return p[first[order]].copy(), rank[inverse.reshape(-1)].astype(np.int32)


def _plane_transform(planes: F64, M: F64) -> F64:
    """``D3DXPlaneTransform(plane, transpose(inverse(M)))`` for each row ``(a, b, c, d)`` (row vectors)."""
    if len(planes) == 0:
        return planes
    return planes @ np.linalg.inv(M).T


class Cloth:
    """A cloth (see the module docstring). Build with :meth:`from_mesh`, :meth:`from_arrays` or :meth:`grid`."""

    def __init__(self, positions: ArrayLike, faces: ArrayLike, *, mass: float | ArrayLike = 1.0,
                 config: ClothConfig | None = None, vertex_map: ArrayLike | None = None, **overrides) -> None:
        cfg = dataclasses.replace(config) if config is not None else ClothConfig()  # never edit the caller's
        for k, val in overrides.items():
            if not hasattr(cfg, k):
                raise TypeError(f"ClothConfig has no setting {k!r}")
            setattr(cfg, k, val)
        cfg.validate()
        self.config = cfg
        pos = np.array(positions, np.float64)
        if pos.ndim != 2 or pos.shape[1] != 3 or not np.all(np.isfinite(pos)):
            raise InputError(f"cloth positions must be finite (N, 3), got shape {pos.shape}")
        self.x0 = pos
        n = len(self.x0)
        self.faces = np.array(faces, np.int32).reshape(-1, 3)
        if len(self.faces) and (self.faces.min() < 0 or self.faces.max() >= n):
            raise InputError(f"cloth face index out of range 0..{n - 1}")
        self.x = self.x0.copy()
        self.v = np.zeros((n, 3))
        self.force = np.zeros((n, 3))
        self.mass = np.broadcast_to(np.asarray(mass, np.float64), (n,)).copy()
        if np.any(self.mass < 0) or not np.all(np.isfinite(self.mass)):
            raise InputError("cloth masses must be finite and >= 0 (0 = pinned)")
        self.inv_mass = np.where(self.mass != 0, 1.0 / np.where(self.mass != 0, self.mass, 1.0), 0.0)
        self.springs = np.zeros((0, 2), np.int32)
        self.rest = np.zeros(0)
        self.ks = np.zeros(0)
        self.kd = np.zeros(0)
        self.kind = np.zeros(0, np.int8)
        self.vertex_map = None if vertex_map is None else np.asarray(vertex_map, np.int32)
        self.normals = np.zeros((n, 3))
        self.colliders = Colliders()
        self.capsules = np.zeros((0, 7))
        self.collision_matrix: F64 | None = None  # book solver: the matrix for ProcessCollisions
        self.transform: F64 | None = None         # row-vector placement of x0 (pinned points follow it)
        self.pins: F64 | None = None              # explicit pinned-point positions (overrides transform)
        self.time = 0.0
        self.contacts = 0
        self.clock = FixedStep(cfg.dt, max_steps=cfg.max_steps_per_advance)
        self._pin_now: F64 | None = None
        self._first = True
        self._buffers: dict[str, np.ndarray] = {}
        K.vertex_normals(self.x, self.faces, self.normals)

    # -- building --------------------------------------------------------------------------------
    @classmethod
    def from_arrays(cls, positions: ArrayLike, faces: ArrayLike, *, springs: str = "edges+cross",
                    ks: float = 8.0, kd: float = 0.5, cross_ks: float | None = None, **kw) -> "Cloth":
        """A cloth on ``positions``/``faces`` with edge springs (``springs="edges"``, the book) and,
        by default, the cross springs of :func:`cross_pairs` (stiffness ``cross_ks``, default ``ks``)."""
        c = cls(positions, faces, **kw)
        n = len(c.x0)
        if springs not in ("edges", "edges+cross", "none"):
            raise InputError(f"springs={springs!r}", expected="'edges', 'edges+cross' or 'none'")
        if springs != "none":
            c._append_springs(edge_pairs(c.faces, n), ks, kd, EDGE)
        if springs == "edges+cross":
            c._append_springs(cross_pairs(c.faces, n), ks if cross_ks is None else cross_ks, kd, CROSS)
        return c

    @classmethod
    def grid(cls, nx: int, ny: int, size: tuple[float, float] = (1.0, 1.0), *, plane: str = "xz", **kw) -> "Cloth":
        pos, faces = grid_mesh(nx, ny, size, plane=plane)
        return cls.from_arrays(pos, faces, **kw)

    @classmethod
    def from_mesh(cls, mesh, *, weld_tolerance: float | None = 1e-5, xcloth: tuple | None = None, **kw) -> "Cloth":
        """A cloth on a :class:`kinema.scene.Mesh` (model space, file vertex order), triangulated.

        ``weld_tolerance`` merges seam-split vertices (``None``: one point per vertex, the book);
        ``xcloth = (masses, springs)`` from :func:`kinema.physics.xcloth.cloth_data` applies the
        file's ClothMasses / ClothSprings as the book's parser does (in vertex indices; on welded
        points a point is pinned when any of its vertices is, else takes their smallest mass)."""
        pos = np.asarray(mesh.positions, np.float64)
        tri = np.asarray(mesh.triangles, np.int32)
        nv = len(pos)
        vmap = None
        if weld_tolerance is not None:
            pts, vmap = weld(pos, weld_tolerance)
            if len(pts) == len(pos):
                vmap = None
            else:
                pos, tri = pts, vmap[tri]
                keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])
                tri = tri[keep]
        c = cls.from_arrays(pos, tri, vertex_map=vmap, **kw)
        if xcloth is not None:
            masses, springs = xcloth
            if vmap is not None:  # per-vertex file data onto welded points: a point is pinned if any of its vertices is
                if masses is not None:
                    m = np.asarray(masses, np.float64).reshape(-1)
                    if len(m) == nv:
                        pm = np.full(len(pos), np.inf)
                        np.minimum.at(pm, vmap, np.where(m == 0, -1.0, m))
                        masses = np.where(pm < 0, 0.0, pm)
                    else:
                        masses = None  # a count that does not match is ignored (CD)
                if springs is not None:
                    sp = np.asarray(springs, np.int64).reshape(-1, 2)
                    if len(sp) and (sp.min() < 0 or sp.max() >= nv):
                        raise InputError(f"ClothSprings: point index out of range 0..{nv - 1}")
                    springs = vmap[sp]
            c.apply_xcloth(masses, springs)
        return c

    def _append_springs(self, pairs: ArrayLike, ks: float, kd: float, kind: int) -> None:
        pairs = np.asarray(pairs, np.int32).reshape(-1, 2)
        if len(pairs) and (pairs.min() < 0 or pairs.max() >= len(self.x0)):
            raise InputError(f"spring point index out of range 0..{len(self.x0) - 1}")
        d = self.x[pairs[:, 1]] - self.x[pairs[:, 0]]
        self.springs = np.concatenate([self.springs, pairs])
        self.rest = np.concatenate([self.rest, np.linalg.norm(d, axis=1)])
        self.ks = np.concatenate([self.ks, np.full(len(pairs), float(ks))])
        self.kd = np.concatenate([self.kd, np.full(len(pairs), float(kd))])
        self.kind = np.concatenate([self.kind, np.full(len(pairs), kind, np.int8)])

    def add_spring(self, p1: int, p2: int, ks: float = 8.0, kd: float = 0.5, kind: int = EDGE) -> bool:
        """The book's ``AddSpring`` (CD): rejects ``p1 == p2`` and duplicates in either orientation;
        rest length from the current positions. Returns whether a spring was added."""
        n = len(self.x0)
        if p1 == p2 or not (0 <= p1 < n and 0 <= p2 < n):
            return False
        s = self.springs
        if len(s) and np.any(((s[:, 0] == p1) & (s[:, 1] == p2)) | ((s[:, 0] == p2) & (s[:, 1] == p1))):
            return False
        self._append_springs([[p1, p2]], ks, kd, kind)
        return True

    def clear_springs(self) -> None:
        self.springs = np.zeros((0, 2), np.int32)
        self.rest = np.zeros(0)
        self.ks = np.zeros(0)
        self.kd = np.zeros(0)
        self.kind = np.zeros(0, np.int8)

    def set_mass(self, point: int, mass: float) -> None:
        """The book's ``SetMass``: only for ``point < NumPoints``; 0 pins the point (1/m = 0)."""
        if 0 <= point < len(self.mass):
            self.mass[point] = mass
            self.inv_mass[point] = 0.0 if mass == 0 else 1.0 / mass

    def set_masses(self, masses: ArrayLike) -> None:
        m = np.asarray(masses, np.float64).reshape(-1)
        if len(m) != len(self.mass):
            raise InputError(f"{len(m)} masses for {len(self.mass)} cloth points")
        if np.any(m < 0) or not np.all(np.isfinite(m)):
            raise InputError("cloth masses must be finite and >= 0 (0 = pinned)")
        self.mass[:] = m
        self.inv_mass[:] = np.where(m != 0, 1.0 / np.where(m != 0, m, 1.0), 0.0)

    def apply_xcloth(self, masses: ArrayLike | None, springs: ArrayLike | None, ks: float = 8.0, kd: float = 0.5) -> None:
        """The book's parser: ``ClothMasses`` applied only when its count matches (CD); ``ClothSprings``
        replaces every spring (default Ks/Kd, rest lengths from the current positions)."""
        if masses is not None:
            m = np.asarray(masses, np.float64).reshape(-1)
            if len(m) == len(self.mass):
                self.set_masses(m)
        if springs is not None:
            pairs = np.asarray(springs, np.int64).reshape(-1, 2)
            n = len(self.x0)
            bad = (pairs < 0) | (pairs >= n)
            if bad.any():
                raise InputError(f"ClothSprings: point index {int(pairs[bad][0])} out of range 0..{n - 1}")
            self.clear_springs()
            self._append_springs(_unique_pairs(pairs[:, 0], pairs[:, 1], n), ks, kd, FILE)

    @property
    def pinned(self) -> NDArray[np.bool_]:
        return self.mass == 0

    @property
    def n_points(self) -> int:
        return len(self.x0)

    def book_springs(self) -> I32:
        """Springs in the book's linked-list order (new springs are pushed at the head)."""
        return self.springs[::-1]

    def set_stiffness(self, ks: float | None = None, *, kind: int | None = None, kd: float | None = None) -> None:
        """Set ``ks`` (``inf``: inextensible in xpbd) and/or ``kd`` of every spring, or of one ``kind``."""
        sel = slice(None) if kind is None else self.kind == kind
        if ks is not None:
            self.ks[sel] = ks
        if kd is not None:
            self.kd[sel] = kd

    # -- the book's calls ------------------------------------------------------------------------
    def set_forces(self, linear_damping: float, gravity: ArrayLike | None, wind: ArrayLike | None,
                   transform: ArrayLike | None, transform_all: bool) -> None:
        """``SetForces`` (spec §2.4)."""
        M = np.eye(4) if transform is None else np.asarray(transform, np.float64).reshape(4, 4)
        g = np.zeros(3) if gravity is None else np.asarray(gravity, np.float64).reshape(3)
        w = np.zeros(3) if wind is None else np.asarray(wind, np.float64).reshape(3)
        K.book_set_forces(self.x, self.v, self.x0, self.mass, self.force, self.springs, self.rest, self.ks, self.kd,
                          self.faces, float(linear_damping), g, gravity is not None, w, wind is not None, M,
                          transform is not None, bool(transform_all))

    def process_forces(self, elapsed: float) -> None:
        """``ProcessForces`` (spec §2.5), ``elapsed`` in seconds."""
        K.book_process_forces(self.x, self.v, self.force, self.mass, self.inv_mass, float(elapsed))

    def process_collisions(self, colliders: Colliders | None = None, transform: ArrayLike | None = None) -> None:
        """``ProcessCollisions`` (spec §2.9) against the spheres and planes of ``colliders``."""
        c = self.colliders if colliders is None else colliders
        M = None if transform is None else np.asarray(transform, np.float64).reshape(4, 4)
        planes = c.planes if M is None else _plane_transform(c.planes, M)
        offset = np.zeros(3) if M is None else M[3, :3].copy()
        K.book_collisions(self.x, self.v, self.mass, np.ascontiguousarray(c.spheres), np.ascontiguousarray(planes), offset)

    def revert(self, stiffness: float, transform: ArrayLike | None = None) -> None:
        """``cSoftbodyMesh::Revert`` (spec §2.11): pull free points toward ``x0`` (placed by ``transform``)."""
        K.book_revert(self.x, self.v, self.mass, self.placed_original(transform), float(stiffness))

    def reset(self) -> None:
        """``Reset`` (CD): positions back to the originals, velocities zero."""
        self.x[:] = self.x0
        self.v[:] = 0.0
        self._pin_now = None
        self._first = True
        K.vertex_normals(self.x, self.faces, self.normals)

    def placed_original(self, transform: ArrayLike | None = None) -> F64:
        """``x0`` transformed by the row-vector matrix (``TransformCoord``, w-divide)."""
        if transform is None:
            return self.x0
        M = np.asarray(transform, np.float64).reshape(4, 4)
        h = self.x0 @ M[:3] + M[3]
        return h[:, :3] / np.where(h[:, 3:] == 0, 1.0, h[:, 3:])

    # -- kinema's stepping -----------------------------------------------------------------------
    def _buf(self, name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
        a = self._buffers.get(name)
        if a is None or a.shape != shape:
            a = np.zeros(shape, dtype)
            self._buffers[name] = a
        return a

    def _pin_goal(self) -> F64:
        if self.pins is not None:
            p = np.asarray(self.pins, np.float64).reshape(-1, 3)
            if len(p) != self.n_points:
                raise InputError(f"{len(p)} pin positions for {self.n_points} cloth points")
            return p
        return self.placed_original(self.transform)

    def _targets(self) -> tuple[F64 | None, float]:
        """Soft-body targets for the step's end and the shape compliance (< 0: none)."""
        return None, -1.0

    def place(self) -> None:
        """Snap every point to its pinned target (``x0`` placed by :attr:`transform`, or :attr:`pins`), velocities zero
        (the book's ``TransformAllPoints = TRUE``)."""
        self.x[:] = self._pin_goal()
        self.v[:] = 0.0
        self._pin_now = self.x.copy()
        self._first = False
        K.vertex_normals(self.x, self.faces, self.normals)

    def step(self, n: int = 1) -> None:
        """Run ``n`` fixed steps of ``config.dt``; pinned points move to the current targets over them."""
        cfg = self.config
        cfg.validate()
        goal = self._pin_goal()
        start = goal if self._pin_now is None else self._pin_now
        tgoal, sc = self._targets()
        tstart = getattr(self, "_target_now", None)
        if tgoal is not None and (tstart is None or tstart.shape != tgoal.shape):
            tstart = tgoal
        pins_move = not np.array_equal(start, goal)
        targets_move = tgoal is not None and not np.array_equal(tstart, tgoal)
        goal_c = np.ascontiguousarray(goal, np.float64)
        tgoal_c = self.x0 if tgoal is None else np.ascontiguousarray(tgoal, np.float64)
        xp = self._xpbd_args() if cfg.solver == "xpbd" else None
        if xp is not None and not pins_move and not targets_move:  # one kernel call for all n steps
            self._xpbd_step(xp, goal_c, goal_c, tgoal_c, tgoal_c, sc, n)
            n_loop = 0
        else:
            n_loop = n
        for k in range(n_loop):
            a0, a1 = k / n, (k + 1) / n
            pf, pt = (start + a0 * (goal - start), start + a1 * (goal - start)) if pins_move else (goal_c, goal_c)
            tf, tt = (tstart + a0 * (tgoal - tstart), tstart + a1 * (tgoal - tstart)) if targets_move else (tgoal_c, tgoal_c)
            if xp is None:
                self._book_step(pt, tt if tgoal is not None else None)
            else:
                self._xpbd_step(xp, pf, pt, tf, tt, sc)
        self._pin_now = goal.copy()
        if tgoal is not None:
            self._target_now = np.array(tgoal, np.float64)
        self.time += n * cfg.dt
        K.vertex_normals(self.x, self.faces, self.normals)

    def advance(self, elapsed: float) -> int:
        """Advance by frame time ``elapsed`` (s) in whole fixed steps (:class:`kinema.timing.FixedStep`)."""
        k = self.clock.advance(elapsed)
        if k:
            self.step(k)
        return k

    def _xpbd_args(self) -> dict:
        """The kernel's arrays that stay the same over one :meth:`step` call."""
        cfg = self.config
        n = self.n_points
        c = self.colliders
        order = self._solve_order()
        ks = self.ks[order]
        return dict(
            p=self._buf("p", (n, 3)), xs=self._buf("xs", (n, 3)), acc=self._buf("acc", (n, 3)),
            lam=self._buf("lam", (len(self.springs),)),
            springs=np.ascontiguousarray(self.springs[order]), rest=np.ascontiguousarray(self.rest[order]),
            comp=np.where(np.isinf(ks), 0.0, 1.0 / np.where(ks > 0, ks, np.inf)),
            cs=self._buf("cell_start", (2 * n + 1,), np.int64), ce=self._buf("cell_entries", (n,), np.int64),
            g=np.asarray(cfg.gravity, np.float64), wind=np.asarray(cfg.wind, np.float64),
            planes=np.ascontiguousarray(c.planes), spheres=np.ascontiguousarray(c.spheres), boxes=np.ascontiguousarray(c.boxes),
            capsules=np.ascontiguousarray(self.capsules, dtype=np.float64).reshape(-1, 7),
            self_distance=self._self_distance() if cfg.self_collision else 0.0,
        )

    def _solve_order(self) -> NDArray[np.intp]:
        """The order XPBD visits the springs in: grouped by colour (no two neighbours in a row), which
        keeps consecutive updates independent (about 25 % faster than mesh order on a 100×100 grid)."""
        key = (id(self.springs), len(self.springs))
        if getattr(self, "_order_key", None) != key:
            col = K.greedy_colors(self.springs, self.n_points) if len(self.springs) else np.zeros(0, np.int64)
            self._order = np.argsort(col, kind="stable")
            self._order_key = key
        return self._order

    def _xpbd_step(self, a: dict, pf: F64, pt: F64, tf: F64, tt: F64, shape_compliance: float, nsteps: int = 1) -> None:
        cfg = self.config
        self.contacts = K.xpbd_step(
            self.x, self.v, self.inv_mass, pf, pt, a["springs"], a["rest"], a["comp"],
            self.faces, a["g"], cfg.damping, a["wind"], cfg.drag, a["planes"], a["spheres"], a["boxes"], a["capsules"],
            cfg.thickness, cfg.friction, cfg.kinetic_friction, tf, tt, shape_compliance, a["self_distance"], self.x0,
            cfg.dt, cfg.substeps, cfg.iterations, a["p"], a["xs"], a["acc"], a["lam"], a["cs"], a["ce"], nsteps,
        )

    def _self_distance(self) -> float:
        d = self.config.self_distance
        if d > 0:
            return d
        edges = self.rest[self.kind == EDGE] if np.any(self.kind == EDGE) else self.rest
        return float(np.median(edges)) if len(edges) else 2.0 * self.config.thickness

    def _book_step(self, pins: F64, targets: F64 | None) -> None:
        cfg = self.config
        m = max(1, int(np.ceil(cfg.dt / cfg.book_max_substep - 1e-9)))
        h = cfg.dt / m
        pinned = self.pinned
        for _ in range(m):
            self.x[pinned] = pins[pinned]
            self.set_forces(cfg.linear_damping, cfg.gravity, cfg.wind if any(cfg.wind) else None, None, False)
            if targets is not None:
                self._book_revert_targets(targets)
            self.process_forces(h)
            self.process_collisions(self.colliders, self.collision_matrix)

    def _book_revert_targets(self, targets: F64) -> None:
        pass

    # -- queries -----------------------------------------------------------------------------------
    def energy(self) -> float:
        """Kinetic + gravitational (``-m g·x``) + elastic (``½ k (L − L₀)²``, finite ``k``) energy of the free points."""
        free = ~self.pinned
        m = self.mass[free]
        ke = 0.5 * float(np.sum(m * np.sum(self.v[free] ** 2, axis=1)))
        pe = -float(np.sum(m[:, None] * self.x[free] * np.asarray(self.config.gravity)))
        k = np.where(np.isfinite(self.ks), self.ks, 0.0)
        return ke + pe + float(K.elastic_energy(self.x, self.springs, self.rest, k))

    def strain(self) -> F64:
        """Per spring ``(L − L₀) / L₀`` (0 for zero rest length)."""
        L = np.linalg.norm(self.x[self.springs[:, 1]] - self.x[self.springs[:, 0]], axis=1)
        return np.where(self.rest > 0, (L - self.rest) / np.where(self.rest > 0, self.rest, 1.0), 0.0)

    def vertex_positions(self) -> F64:
        """Positions per mesh vertex (file order): the points mapped back through the weld map."""
        return self.x if self.vertex_map is None else self.x[self.vertex_map]

    def vertex_normals(self) -> F64:
        return self.normals if self.vertex_map is None else self.normals[self.vertex_map]


class SoftBody(Cloth):
    """A cloth that springs back to its original -- or an animated -- shape (the book's ``cSoftbodyMesh``).

    Targets are :attr:`x0` placed by :attr:`transform`, or :attr:`targets` ``(N, 3)`` when set
    (e.g. skinned vertex positions). xpbd: zero-length springs of stiffness ``shape_stiffness`` per
    unit mass to the targets (``ω = sqrt(shape_stiffness)`` rad/s of bounce, independent of the
    step); book: ``Revert(stiffness)`` before each ``ProcessForces`` (the CD demo's order), with
    ``frame_independent`` scaling it as ``1 − (1 − k)^(h/dt_ref)`` per substep ``h``.
    """

    def __init__(self, *args, shape_stiffness: float = 400.0, stiffness: float = 0.3, dt_ref: float | None = None, **kw) -> None:
        super().__init__(*args, **kw)
        self.shape_stiffness = float(shape_stiffness)
        self.stiffness = float(stiffness)
        self.dt_ref = dt_ref
        self.targets: F64 | None = None

    def _targets(self) -> tuple[F64 | None, float]:
        t = self.placed_original(self.transform) if self.targets is None else np.asarray(self.targets, np.float64).reshape(-1, 3)
        if len(t) != self.n_points:
            raise InputError(f"{len(t)} soft-body targets for {self.n_points} points")
        comp = 0.0 if np.isinf(self.shape_stiffness) else 1.0 / self.shape_stiffness if self.shape_stiffness > 0 else -1.0
        return t, comp

    def _book_revert_targets(self, targets: F64) -> None:
        k = self.stiffness
        if self.dt_ref:
            m = max(1, int(np.ceil(self.config.dt / self.config.book_max_substep - 1e-9)))
            k = 1.0 - (1.0 - k) ** ((self.config.dt / m) / self.dt_ref)
        K.book_revert(self.x, self.v, self.mass, np.ascontiguousarray(targets), float(k))
