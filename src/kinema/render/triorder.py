"""Triangle order for vertex reuse: batches of triangles that share as many vertices as possible.

A rasteriser shades each vertex once per batch of triangles it appears in. Mesa's llvmpipe (the
renderer on a machine without a GPU) shades a triangle list in batches of 1023 indices (341
triangles): every distinct vertex of a batch runs the vertex shader once, a vertex shared by
triangles of two batches runs twice. The .X files' own order scatters neighbours: tiny.x's 6841
triangles cost 8092 vertex shader runs in the file's order (4432 distinct vertices). This module
reorders the triangles of each material subset into compact batches (grown greedily over shared
vertices, like a meshlet builder): tiny.x then costs about 4970. The picture does not change (the
same triangles, depth tested); any GPU's post-transform cache profits from the same locality.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

__all__ = ["BATCH_TRIANGLES", "reuse_order", "batch_vertex_runs"]

#: Triangles per batch: llvmpipe's draw module splits indexed triangle lists every 1023 indices.
BATCH_TRIANGLES = 341


def reuse_order(triangles: NDArray[np.integer], n_vertices: int, batch: int = BATCH_TRIANGLES) -> NDArray[np.int64]:
    """A permutation of ``triangles`` (T, 3) that groups them into compact batches of ``batch``."""
    tris = np.ascontiguousarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(tris) and (tris.min() < 0 or tris.max() >= n_vertices):
        raise ValueError(f"triangle indices outside 0..{n_vertices - 1}")
    if len(tris) <= 1:
        return np.arange(len(tris), dtype=np.int64)
    flat = tris.reshape(-1)
    counts = np.bincount(flat, minlength=n_vertices)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    adj = (np.argsort(flat, kind="stable") // 3).astype(np.int64)  # triangles of each vertex, CSR
    return _order(tris, start, adj, int(batch))


@nb.njit(cache=True)
def _order(tris, start, adj, batch):  # type: ignore[no-untyped-def]
    T = len(tris)
    nv = len(start) - 1
    out = np.empty(T, np.int64)
    emitted = np.zeros(T, np.bool_)
    score = np.zeros(T, np.int64)
    score_seg = np.full(T, -1, np.int64)
    vert_seg = np.full(nv, -1, np.int64)
    cap = len(adj) + 1
    queues = np.empty((3, cap), np.int64)  # triangles by how many of their vertices are in the batch
    n_out = 0
    seed = 0
    seg = 0
    while n_out < T:
        head = np.zeros(3, np.int64)
        tail = np.zeros(3, np.int64)
        in_batch = 0
        while in_batch < batch and n_out < T:
            t = -1
            for k in range(3):  # 3 shared vertices first (free), then 2, then 1
                while head[k] < tail[k]:
                    u = queues[k, head[k]]
                    head[k] += 1
                    if not emitted[u] and score_seg[u] == seg and score[u] == 3 - k:
                        t = u
                        break
                if t >= 0:
                    break
            if t < 0:  # nothing adjacent: start from the first triangle not yet placed
                while emitted[seed]:
                    seed += 1
                t = seed
            emitted[t] = True
            out[n_out] = t
            n_out += 1
            in_batch += 1
            for c in range(3):
                v = tris[t, c]
                if vert_seg[v] == seg:
                    continue
                vert_seg[v] = seg
                for j in range(start[v], start[v + 1]):
                    u = adj[j]
                    if emitted[u]:
                        continue
                    if score_seg[u] != seg:
                        score_seg[u] = seg
                        score[u] = 0
                    score[u] += 1
                    k = 3 - score[u]
                    if tail[k] < cap:
                        queues[k, tail[k]] = u
                        tail[k] += 1
        seg += 1
    return out


def batch_vertex_runs(indices: NDArray[np.integer], batch: int = BATCH_TRIANGLES) -> int:
    """Vertex shader runs for a triangle list shaded in batches of ``batch`` triangles (distinct
    vertices per batch, summed): the figure :func:`reuse_order` lowers."""
    idx = np.asarray(indices).reshape(-1)
    n = batch * 3
    return int(sum(len(np.unique(idx[s:s + n])) for s in range(0, len(idx), n)))
