"""Fuzz the .X reader with hypothesis: mutated real files raise XFileError or read (and round-trip).

Bounded in time: ``KINEMA_FUZZ_SECONDS`` (default 20; CI sets 60). Hypothesis runs in rounds of
examples until the budget is spent, so a failure is still shrunk to a minimal mutation list.
"""

import os
import time

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from tests.conftest import SHARED, shared_path
from tests.fuzz.mutate import OPS, check, mutate, seeds

BUDGET = float(os.environ.get("KINEMA_FUZZ_SECONDS", "20"))

mutation = st.tuples(st.sampled_from(OPS), st.floats(0, 1, allow_nan=False), st.binary(min_size=0, max_size=8))


@pytest.mark.slow
def test_fuzz_reader_only_raises_xfileerror():
    shared_path("corpus", "x")
    corpus = seeds(SHARED)
    assert corpus
    outcomes = {"rejected": 0, "read": 0, "roundtrip": 0}

    # derandomize=False: under CI=true Hypothesis loads its "ci" profile (derandomize=True), which
    # would repeat the same examples every round instead of exploring for the whole budget.
    @settings(max_examples=150, deadline=None, database=None, derandomize=False, phases=[Phase.generate, Phase.shrink], suppress_health_check=list(HealthCheck))
    @given(st.integers(0, len(corpus) - 1), st.lists(mutation, min_size=1, max_size=6))
    def one(i, muts):
        outcomes[check(mutate(corpus[i], muts))] += 1

    end = time.monotonic() + BUDGET
    rounds = 0
    while time.monotonic() < end or rounds == 0:
        one()
        rounds += 1
    total = sum(outcomes.values())
    assert total >= 150
    assert outcomes["rejected"] > 0 and outcomes["roundtrip"] > 0, outcomes
