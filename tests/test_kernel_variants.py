"""The smooth-law kernel variants compute what the general functions compute, bit for bit.

``kernel.reference_functions`` hands a run without the exact stick-slip law the ``*_smooth`` /
``jump_bilateral`` variants, whose stick-slip, analysis-path and re-tension branches numba
prunes at compile time (``benchmarks/compile_profile.py`` shows what is then not compiled);
the branches they keep are the general functions' own code, so the numbers must not move.
"""

from __future__ import annotations

import numpy as np
import pytest

from pendulab import load_scenario
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.parameters import pack


@pytest.mark.parametrize("cable", ["bilateral", "unilateral"])
def test_smooth_variants_are_bit_identical_to_the_general_functions(cable):
    sc = load_scenario("fig09_bifurcation", {"rig.cable": cable})
    p = pack(sc).p
    rhs, events, jump, diagnostics = K.reference_functions(p)
    assert (rhs, events, diagnostics) == (K.rhs_smooth, K.events_smooth, K.diagnostics_smooth)
    assert jump is (K.jump_bilateral if cable == "bilateral" else K.jump_smooth)
    rng = np.random.default_rng(5)
    y0 = np.zeros(pack(sc).n_state)
    y0[:8] = sc.initial_state()
    modes = (0, K.SLACK) if cable == "unilateral" else (0,)
    for _ in range(200):
        y = y0.copy()
        y[:8] += 0.3 * rng.standard_normal(8)
        t = float(rng.uniform(0.0, 100.0))
        for mode in modes:
            ref, got = np.empty(y.size), np.empty(y.size)
            K.rhs(t, y, p, mode, ref)
            rhs(t, y, p, mode, got)
            np.testing.assert_array_equal(got, ref)
            K.events(t, y, p, mode, ref[:K.N_EVENTS])
            events(t, y, p, mode, got[:K.N_EVENTS])
            np.testing.assert_array_equal(got[:K.N_EVENTS], ref[:K.N_EVENTS])
            for k in range(K.N_EVENTS):
                y_ref, y_got = y.copy(), y.copy()
                assert jump(t, y_got, p, mode, k) == K.jump(t, y_ref, p, mode, k)
                np.testing.assert_array_equal(y_got, y_ref)
    ts = rng.uniform(0.0, 100.0, 20)
    ys = np.tile(y0, (20, 1))
    ys[:, :8] += 0.1 * rng.standard_normal((20, 8))
    ms = np.zeros(20, dtype=np.int64)
    ref, got = np.zeros((20, 16)), np.zeros((20, 16))
    K.diagnostics(ts, ys, ms, p, ref)
    diagnostics(ts, ys, ms, p, got)
    np.testing.assert_array_equal(got, ref)


def test_the_stick_slip_law_and_the_analysis_path_get_their_functions():
    p = pack(load_scenario("fig09_bifurcation", {"friction.model": "stick_slip"})).p
    assert K.reference_functions(p) == (K.rhs, K.events, K.jump, K.diagnostics)
    p = pack(load_scenario("fig09_bifurcation")).p
    p[P.ANALYSIS_PATH] = 1.0
    assert K.reference_functions(p)[0] is K.analysis_rhs(p)
