"""narrowphase._reduce4 (keep the deepest and three spanning points of a clipped contact patch)
against a plain-Python transcription of its first version, which kept the chosen rows in arrays."""

import numpy as np
import pytest

from kinema.physics.narrowphase import _reduce4


def _reference(pts: np.ndarray, m: int) -> tuple[int, np.ndarray]:
    pts = pts.copy()
    if m <= 4:
        return m, pts
    P = pts[:m, 3:6]
    best = int(np.argmax(pts[:m, 6]))  # first maximum, as the kernel's strict '>'
    d = ((P - P[best]) ** 2).sum(axis=1)
    b1 = int(np.argmax(d))
    e = P[b1] - P[best]
    cr = np.cross(e, P - P[best])
    a = np.linalg.norm(cr, axis=1)
    b2 = int(np.argmax(a))
    ref = cr[b2] if a[b2] > -1.0 else np.zeros(3)
    s = cr @ ref
    b3 = int(np.argmin(s)) if s.min() < 0.0 else best
    keep, rows = [], []
    for k in (best, b1, b2, b3):
        if k not in keep:
            keep.append(k)
            rows.append(pts[k].copy())
    for i, r in enumerate(rows):
        pts[i] = r
    return len(rows), pts


@pytest.mark.parametrize("seed", range(40))
def test_reduce4_matches_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 17))
    pts = rng.standard_normal((16, 7))
    if seed % 4 == 1:  # repeated points: the chosen rows coincide and must be kept once
        pts[1:m] = pts[0]
    if seed % 4 == 2:  # collinear patch: no point off the first edge
        pts[:m, 3:6] = np.outer(rng.standard_normal(m), [1.0, 2.0, -0.5])
    want_n, want = _reference(pts, m)
    got = pts.copy()
    n = _reduce4(got, m)
    assert n == want_n
    np.testing.assert_array_equal(got[:n], want[:n])
    if m > 4:
        assert 1 <= n <= 4
        assert got[0, 6] == pts[:m, 6].max()  # the deepest point first
