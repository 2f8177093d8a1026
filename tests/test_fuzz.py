"""Fuzz: generated bad scenario files, ``--set`` overrides, study and engine options and
command-line arguments of every command (``fuzz_inputs``). Every case ends with exit 0 or exit
2 and one ``error:`` line naming the key; never a traceback, never a hang past its limit.
Bounded for CI: a few examples per kind. ``benchmarks/fuzz_inputs.py`` runs 1000."""

from __future__ import annotations

import random

import pytest
from fuzz_inputs import KINDS, generate, run_case
from hypothesis import given, settings
from hypothesis import strategies as st

#: seconds a case may take before it counts as a hang (runs are bounded to a few seconds)
LIMIT_S = 60.0


@pytest.mark.parametrize("kind", sorted(KINDS))
@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1))
def test_generated_bad_inputs_are_refused_cleanly(tmp_path_factory, kind, seed):
    folder = tmp_path_factory.mktemp(kind)
    case = generate(random.Random(seed), folder, kind)
    verdict = run_case(case, LIMIT_S)
    assert verdict.outcome in ("ok", "refused"), verdict.detail
