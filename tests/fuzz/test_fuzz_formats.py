"""Fuzz every reader but .X (and the video-texture decoder) with hypothesis: mutated files raise InputError (naming the file) or
load to finite data with valid indices (see formats.py).

Bounded in time: each format gets ``KINEMA_FUZZ_SECONDS`` / (number of formats) seconds, at least
3 (default 20: 3 s each, 27 s for the nine formats; CI sets 60: 6.7 s each), in rounds of examples until
spent, so a failure is still shrunk to a minimal mutation list.
"""

import os
import time

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from tests.conftest import SHARED, shared_path
from tests.fuzz.formats import FORMATS, GLTF_OPS, OPS, check, mutate_format, seeds

BUDGET = max(3.0, float(os.environ.get("KINEMA_FUZZ_SECONDS", "20")) / len(FORMATS))
#: formats whose seeds are all real files under ../shared (the others also have generated seeds)
NEEDS_SHARED = {"ms3d": ("corpus", "ms3d"), "lwv": ("book", "cd", "Chap11"), "ipa": ("book", "cd", "Chap11")}


@pytest.mark.slow
@pytest.mark.parametrize("fmt", FORMATS)
def test_fuzz_reader_only_raises_input_error(fmt, tmp_path):
    if fmt in NEEDS_SHARED:
        shared_path(*NEEDS_SHARED[fmt])
    corpus = seeds(SHARED, fmt, tmp_path / "seeds")
    assert corpus
    # the seeds themselves keep the property, and read (but the corpus's malformed_zero_numvertices.md2)
    assert [check(fmt, data, tmp_path) for data in corpus].count("rejected") <= (1 if fmt == "md2" else 0)
    outcomes = {"rejected": 0, "read": 0}
    ops = GLTF_OPS if fmt in ("glb", "gltf", "rhubarb") else OPS
    mutation = st.tuples(st.sampled_from(ops), st.floats(0, 1, allow_nan=False), st.binary(min_size=0, max_size=8))

    # derandomize=False: see test_fuzz_x.py (CI's profile would repeat the same examples each round)
    @settings(max_examples=100, deadline=None, database=None, derandomize=False, phases=[Phase.generate, Phase.shrink],
              suppress_health_check=list(HealthCheck))
    @given(st.integers(0, len(corpus) - 1), st.lists(mutation, min_size=1, max_size=6))
    def one(i, muts):
        outcomes[check(fmt, mutate_format(fmt, corpus[i], muts), tmp_path)] += 1

    end = time.monotonic() + BUDGET
    rounds = 0
    while time.monotonic() < end or rounds == 0:
        one()
        rounds += 1
    assert sum(outcomes.values()) >= 100
    assert outcomes["rejected"] > 0 and outcomes["read"] > 0, outcomes
