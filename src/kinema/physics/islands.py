"""Simulation islands: groups of bodies that can act on each other in a step, solved independently.

Two dynamic bodies are in one island when a joint links them or the broad phase found them as a
candidate pair for this step (static bodies belong to none). Islands share no body, contact or
joint, so the solver runs them on different threads and gets the same numbers as one after the
other. Each island's lists are contiguous slices of CSR arrays (``start`` has one entry more
than there are islands); ``order`` lists the islands largest first, the order in which the
threads take them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_J = dict(cache=True, nogil=True, error_model="numpy")

__all__ = ["build_islands"]


@njit(**_J)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(**_J)
def _union(parent, a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra != rb:
        if ra < rb:
            parent[rb] = ra
        else:
            parent[ra] = rb


@njit(**_J)
def _csr(keys, n_keys):
    """Items ``0..len(keys)-1`` grouped by key (stable): ``(start (n_keys+1), items)``; key < 0: none."""
    start = np.zeros(n_keys + 1, np.int64)
    for k in keys:
        if k >= 0:
            start[k + 1] += 1
    for i in range(n_keys):
        start[i + 1] += start[i]
    fill = start[:-1].copy()
    items = np.empty(start[n_keys], np.int64)
    for i in range(keys.shape[0]):
        k = keys[i]
        if k >= 0:
            items[fill[k]] = i
            fill[k] += 1
    return start, items


@njit(**_J)
def build_islands(inv_m, ji, pairs, npairs, nodes, tree_start, per_body, per_pair):
    """Islands of this step. Returns ``(bstart, bodies, pstart, pairs (P, 2), jstart, joints,
    tstart, trees, cstart, order)``: per island its bodies (ascending), candidate pairs
    (in broad-phase order), joints, joint trees, the first row of its part of the contact
    buffers (bounded by ``per_body`` contacts per body and ``per_pair`` per pair); ``order``: the
    islands by estimated cost, largest first."""
    n = inv_m.shape[0]
    parent = np.arange(n)
    for j in range(ji.shape[0]):
        a = ji[j, 0]
        b = ji[j, 1]
        if a >= 0 and b >= 0 and inv_m[a] > 0.0 and inv_m[b] > 0.0:
            _union(parent, a, b)
    for p in range(npairs):
        a = pairs[p, 0]
        b = pairs[p, 1]
        if inv_m[a] > 0.0 and inv_m[b] > 0.0:
            _union(parent, a, b)
    label = np.full(n, -1, np.int64)
    isl = np.full(n, -1, np.int64)
    m = 0
    for i in range(n):
        if inv_m[i] == 0.0:
            continue
        r = _find(parent, i)
        if label[r] < 0:
            label[r] = m
            m += 1
        isl[i] = label[r]
    bstart, bodies = _csr(isl, m)
    pk = np.empty(npairs, np.int64)
    for p in range(npairs):
        a = pairs[p, 0]
        pk[p] = isl[a] if inv_m[a] > 0.0 else isl[pairs[p, 1]]
    pstart, porder = _csr(pk, m)
    ipairs = np.empty((npairs, 2), np.int32)
    for t in range(npairs):
        ipairs[t, 0] = pairs[porder[t], 0]
        ipairs[t, 1] = pairs[porder[t], 1]
    jk = np.empty(ji.shape[0], np.int64)
    for j in range(ji.shape[0]):
        a = ji[j, 0]
        b = ji[j, 1]
        jk[j] = isl[b] if inv_m[b] > 0.0 else (isl[a] if a >= 0 else -1)
    jstart, joints = _csr(jk, m)
    nt = tree_start.shape[0] - 1
    tk = np.empty(nt, np.int64)
    for t in range(nt):
        k = tree_start[t]
        while nodes[k, 0] != 0:  # the first body node of the tree
            k += 1
        tk[t] = isl[nodes[k, 1]]
    tstart, trees = _csr(tk, m)
    cstart = np.zeros(m + 1, np.int64)
    cost = np.empty(m)
    for s in range(m):
        nb = bstart[s + 1] - bstart[s]
        npr = pstart[s + 1] - pstart[s]
        cstart[s + 1] = cstart[s] + per_body * nb + per_pair * npr
        cost[s] = nb + 3.0 * npr
    # the islands largest first: threads take them in this order from a shared counter
    # (``xpbd._step_islands``), so the long ones start first and the short ones fill the gaps
    order = np.argsort(-cost, kind="mergesort")
    return bstart, bodies, pstart, ipairs, jstart, joints, tstart, trees, cstart, order
