"""Property: any mutation of a real MD2 file either loads or raises FormatError -- nothing else escapes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinema.errors import FormatError
from kinema.io.md2 import parse_md2
from kinema.scene.from_md2 import scene_from_md2
from conftest import shared_path


@pytest.fixture(scope="module")
def seed_bytes() -> bytes:
    return shared_path("corpus", "md2", "irrlicht", "gun.md2").read_bytes()


@pytest.mark.shared
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(muts=st.lists(st.tuples(st.sampled_from(["flip", "int", "cut"]), st.integers(0, 1 << 20), st.integers(-(1 << 31), (1 << 31) - 1)),
                     min_size=1, max_size=4))
def test_mutated_md2_loads_or_raises_format_error(seed_bytes: bytes, muts: list) -> None:
    data = bytearray(seed_bytes)
    for kind, pos, val in muts:
        if kind == "cut":
            data = data[: pos % (len(data) + 1)]
        elif not data:
            continue
        elif kind == "flip":
            data[pos % len(data)] ^= 1 << (val % 8)
        else:  # overwrite 4 bytes with an int32, mostly in the header (counts and offsets)
            at = (pos % 17) * 4 if pos % 3 else pos % max(len(data) - 3, 1)
            data[at : at + 4] = int(val).to_bytes(4, "little", signed=True)
    try:
        md2 = parse_md2(bytes(data))
    except FormatError:
        return
    with np.errstate(all="ignore"):
        scene = scene_from_md2(md2, None)
    assert scene.meshes[0].n_vertices > 0 or md2.n_triangles == 0
