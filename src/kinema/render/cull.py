"""Triangles that cannot make a pixel, dropped on the CPU before a software rasteriser sees them.

Mesa's llvmpipe sets up every triangle it is given on the calling thread (primitive assembly,
clipping, culling, edge equations) before it finds that a triangle faces away or covers no pixel
centre. A CPU-posed mesh (CPU skinning, cloth) already has its vertices here, so one compiled pass
can drop those triangles first: a back face (GL culls it anyway) or a triangle whose bounding box,
inside the viewport, holds no pixel centre (no fragment: a pixel is drawn only where its centre is
covered). The picture stays the same, bit for bit: the tests keep every triangle within a margin
of either boundary (1/64 pixel, four times llvmpipe's 1/256 snapping; an area margin that bounds
what that snapping can change), every triangle with a vertex at or behind the eye plane (GL clips
those), and with multisampling only the back-face and off-screen tests run (samples are not at
pixel centres). The distant crowd of ``bench/bench_render_crowd.py`` keeps about one triangle in
eight; a close Tiny about half.

The renderer uses this on software rasterisers only (:class:`~kinema.render.renderer.Renderer`'s
``cull``): a GPU sets triangles up in hardware, faster than this pass.

Many draws of one mesh (a crowd) are culled either all at once over every core
(:func:`visible_triangles_many`) or, while the caller draws, on a second thread in draw order
(:class:`BackgroundCull`): llvmpipe sets up a draw's triangles on the calling thread while its
rasteriser threads wait for the frame's end, so a second core is free for culling the next draws.
"""

from __future__ import annotations

import os
import queue
import threading

import numba as nb
import numpy as np
from numba import prange, types
from numba.extending import intrinsic
from numpy.typing import NDArray

__all__ = ["visible_triangles", "visible_triangles_many", "BackgroundCull", "MARGIN_PX"]

#: how far inside a boundary a vertex may be moved by the rasteriser's snapping and the GPU's
#: float32 transform and still be treated as exact (pixels)
MARGIN_PX = 1.0 / 64.0


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _visible(p, m, tris, sub_first, sub_count, width, height, centres, w, keep, out, out_first, out_count):  # pragma: no cover - compiled
    e = MARGIN_PX
    n = p.shape[0] // 3
    X, Y, LX, HX, LY, HY, CL = w[0], w[1], w[2], w[3], w[4], w[5], w[6]
    m00, m10, m20, m30 = m[0, 0], m[1, 0], m[2, 0], m[3, 0]
    m01, m11, m21, m31 = m[0, 1], m[1, 1], m[2, 1], m[3, 1]
    m03, m13, m23, m33 = m[0, 3], m[1, 3], m[2, 3], m[3, 3]
    lo_e, hi_e = (0.5 + e, 0.5 - e) if centres else (e, -e)
    for i in range(n):  # window x, y, and the pixel-centre columns/rows around them (vectorises)
        a, b, c = np.float64(p[3 * i]), np.float64(p[3 * i + 1]), np.float64(p[3 * i + 2])
        cx = a * m00 + b * m10 + c * m20 + m30
        cy = a * m01 + b * m11 + c * m21 + m31
        cw = a * m03 + b * m13 + c * m23 + m33
        good = cw > 1e-6 * (abs(cx) + abs(cy) + 1.0)  # else at or behind the eye plane: GL clips
        r = 0.5 / (cw if good else 1.0)
        x = (cx * r + 0.5) * width
        y = (cy * r + 0.5) * height
        X[i] = x
        Y[i] = y
        CL[i] = 0.0 if good else 1.0
        # the first pixel centre at or after x (less the margin), the last at or before it; with
        # multisampling the box itself, widened by the margin
        LX[i] = np.ceil(x - lo_e) if centres else x - lo_e
        HX[i] = np.floor(x - hi_e) if centres else x - hi_e
        LY[i] = np.ceil(y - lo_e) if centres else y - lo_e
        HY[i] = np.floor(y - hi_e) if centres else y - hi_e
    # the viewport: pixel centres 0 .. size - 1, or (multisampling) the area 0 .. size
    wx, wy = (width - 1.0, height - 1.0) if centres else (width, height)
    for t in range(tris.shape[0]):  # which triangles stay (nothing carried from one to the next)
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        ux, uy, vx, vy = X[b] - X[a], Y[b] - Y[a], X[c] - X[a], Y[c] - Y[a]
        # > 0: counter-clockwise in window space, a back face (front faces are clockwise)
        back = ux * vy - vx * uy > 4.0 * e * (abs(ux) + abs(uy) + abs(vx) + abs(vy)) + 16.0 * e * e
        x_lo = max(min(LX[a], min(LX[b], LX[c])), 0.0)
        x_hi = min(max(HX[a], max(HX[b], HX[c])), wx)
        y_lo = max(min(LY[a], min(LY[b], LY[c])), 0.0)
        y_hi = min(max(HY[a], max(HY[b], HY[c])), wy)
        keep[t] = (not back and x_lo <= x_hi and y_lo <= y_hi) or CL[a] + CL[b] + CL[c] != 0.0
    k = 0
    for s in range(sub_first.shape[0]):
        out_first[s] = k
        for t in range(sub_first[s], sub_first[s] + sub_count[s]):
            out[k, 0] = tris[t, 0]
            out[k, 1] = tris[t, 1]
            out[k, 2] = tris[t, 2]
            k += np.int64(keep[t])
        out_count[s] = k - out_first[s]
    return k


@nb.njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def _visible_many(p, m, tris, sub_first, sub_count, width, height, centres, w, keep, out, out_first, out_count, kept):  # pragma: no cover - compiled
    nth = w.shape[0]
    for th in prange(nth):  # one mesh drawn many times (a crowd): the draws over the cores, scratch per thread
        for d in range(th, p.shape[0], nth):
            kept[d] = _visible(p[d], m[d], tris, sub_first, sub_count, width, height, centres, w[th], keep[th], out[d], out_first[d], out_count[d])


@intrinsic
def _publish(typingctx, arr, value):  # type: ignore[no-untyped-def]
    """``arr[0] = value`` as a release store: every store before it is visible to a thread that
    reads the new value (what the drawing thread waits on)."""
    sig = types.void(arr, value)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        v = context.cast(builder, args[1], signature.args[1], types.int64)
        builder.store_atomic(v, ary.data, "release", 8)
        return context.get_dummy_value()

    return sig, codegen


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _visible_in_order(p, m, tris, sub_first, sub_count, width, height, centres, w, keep, out, out_first, out_count, kept, done):  # pragma: no cover - compiled
    for d in range(p.shape[0]):  # one draw after another, each announced in done[0] as it is ready
        kept[d] = _visible(p[d], m[d], tris, sub_first, sub_count, width, height, centres, w, keep, out[d], out_first[d], out_count[d])
        _publish(done, d + 1)


def _subset_arrays(subsets: list[tuple[int, int, int]]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    n = len(subsets)
    return (np.fromiter((f // 3 for _, f, _ in subsets), np.int64, n), np.fromiter((c // 3 for _, _, c in subsets), np.int64, n))


def visible_triangles(positions: NDArray[np.float32], world_view_proj: NDArray[np.float64], triangles: NDArray[np.int32],
                      subsets: list[tuple[int, int, int]], size: tuple[int, int], *, pixel_centres: bool = True,
                      ) -> tuple[NDArray[np.int32], list[tuple[int, int, int]]]:
    """The triangles of ``triangles (T, 3)`` (indices into ``positions (N, 3)``, the mesh's render
    vertices) that can make a pixel, and ``subsets`` ``(material, first index, index count)``
    renumbered for them. ``world_view_proj``: the row-vector ``world @ view @ GL projection``;
    ``size``: the viewport ``(width, height)``; ``pixel_centres`` ``False`` under multisampling."""
    out, subs = visible_triangles_many(np.asarray(positions)[None], np.asarray(world_view_proj)[None], triangles, subsets, size,
                                       pixel_centres=pixel_centres)
    last = subs[0][-1] if subs[0] else (0, 0, 0)
    return out[0, : (last[1] + last[2]) // 3], subs[0]


def visible_triangles_many(
    positions: NDArray[np.float32],
    world_view_proj: NDArray[np.float64],
    triangles: NDArray[np.int32],
    subsets: list[tuple[int, int, int]],
    size: tuple[int, int],
    *,
    pixel_centres: bool = True,
    out: NDArray[np.int32] | None = None,
) -> tuple[NDArray[np.int32], list[list[tuple[int, int, int]]]]:
    """:func:`visible_triangles` for ``D`` draws of one mesh at once, over every core:
    ``positions (D, N, 3)``, ``world_view_proj (D, 4, 4)``; returns ``triangles (D, T, 3)``, of
    which draw ``d`` uses the first ``first + count`` of its last subset, and each draw's subsets.
    ``out``: an int32 array of at least that shape to write them into (reused frame to frame)."""
    d = len(positions)
    nth = 1 if d == 1 else max(1, min(nb.get_num_threads(), d))
    a = _Draws(positions, world_view_proj, triangles, subsets, size, pixel_centres, out, nth)
    p, m, common, w, keep, out, out_first, out_count, kept = a.p, a.m, a.common, a.w, a.keep, a.out, a.first, a.count, a.kept
    if nth == 1:  # (one draw: no threads to start)
        for k in range(d):
            kept[k] = _visible(p[k], m[k], *common, w[0], keep[0], out[k], out_first[k], out_count[k])
    else:
        _visible_many(p, m, *common, w, keep, out, out_first, out_count, kept)
    return out[:d, : len(triangles)], [a.subsets_of(k) for k in range(d)]


class _Draws:
    """The kernels' arrays for ``D`` draws of one mesh (``threads``: scratch for that many)."""

    def __init__(self, positions, world_view_proj, triangles, subsets, size, pixel_centres, out, threads) -> None:  # type: ignore[no-untyped-def]
        d, t = len(positions), len(triangles)
        first, count = _subset_arrays(subsets)
        self.subsets = subsets
        self.p = np.ascontiguousarray(positions, np.float32).reshape(d, -1)
        self.m = np.ascontiguousarray(world_view_proj, dtype=np.float64)
        self.common = (triangles, first, count, float(size[0]), float(size[1]), bool(pixel_centres))
        self.w = np.empty((threads, 7, self.p.shape[1] // 3), np.float64)  # per vertex: window x, y, box, clipped (SoA: vectorises)
        self.keep = np.empty((threads, t), np.bool_)
        if out is None or out.shape[0] < d or out.shape[1] < t or out.dtype != np.int32:
            out = np.empty((d, t, 3), np.int32)
        self.out = out
        self.first = np.empty((d, len(subsets)), np.int64)
        self.count = np.empty((d, len(subsets)), np.int64)
        self.kept = np.empty(d, np.int64)

    def subsets_of(self, k: int) -> list[tuple[int, int, int]]:
        """Draw ``k``'s subsets ``(material, first index, index count)`` over its kept triangles."""
        return [(mi, int(self.first[k, s]) * 3, int(self.count[k, s]) * 3) for s, (mi, _, _) in enumerate(self.subsets)]


class BackgroundCull:
    """:func:`visible_triangles_many` on a second thread, draw after draw, while the caller draws
    the draws already culled: :meth:`wait` ``(d)`` returns draw ``d``'s triangles and subsets as
    soon as they are ready. One worker thread serves every instance, one job at a time."""

    _jobs: "queue.SimpleQueue[BackgroundCull]" = queue.SimpleQueue()
    _thread: threading.Thread | None = None
    _lock = threading.Lock()

    def __init__(self, positions: NDArray[np.float32], world_view_proj: NDArray[np.float64], triangles: NDArray[np.int32],
                 subsets: list[tuple[int, int, int]], size: tuple[int, int], *, pixel_centres: bool = True,
                 out: NDArray[np.int32] | None = None) -> None:
        self._draws = a = _Draws(positions, world_view_proj, triangles, subsets, size, pixel_centres, out, 1)
        self.out = a.out
        self._done = np.zeros(1, np.int64)
        self._error: BaseException | None = None
        self._started = threading.Event()
        self._args = (a.p, a.m, *a.common, a.w[0], a.keep[0], a.out, a.first, a.count, a.kept, self._done)
        self._n = len(positions)
        with BackgroundCull._lock:
            if BackgroundCull._thread is None or not BackgroundCull._thread.is_alive():
                BackgroundCull._thread = threading.Thread(target=BackgroundCull._serve, name="kinema-cull", daemon=True)
                BackgroundCull._thread.start()
            self._worker = BackgroundCull._thread
        BackgroundCull._jobs.put(self)
        self._started.wait()  # (blocks, so the worker gets the interpreter lock at once; it drops it in the kernel)

    @staticmethod
    def _serve() -> None:
        while True:
            job = BackgroundCull._jobs.get()
            job._started.set()
            try:
                _visible_in_order(*job._args)
            except BaseException as e:  # pragma: no cover - the kernel raises nothing; kept for safety
                job._error = e
                job._done[0] = job._n

    def wait(self, d: int) -> tuple[NDArray[np.int32], list[tuple[int, int, int]]]:
        """Draw ``d``'s triangles (a view of ``out``) and its subsets, once culled."""
        done = self._done
        while done[0] <= d:  # (the worker is usually a draw ahead)
            if not self._worker.is_alive() and done[0] <= d:
                raise RuntimeError("kinema's culling thread stopped before this frame's draws were culled")
            os.sched_yield()
        if self._error is not None:
            raise self._error
        return self.out[d, : self._draws.kept[d]], self._draws.subsets_of(d)

    def finish(self) -> None:
        """Wait for every draw (the worker must be done with ``out`` before it is reused)."""
        if self._n:
            self.wait(self._n - 1)


def _after_fork_in_child() -> None:  # a forked process has no worker thread: start afresh there
    BackgroundCull._jobs = queue.SimpleQueue()
    BackgroundCull._thread = None
    BackgroundCull._lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)
