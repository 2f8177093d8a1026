"""The smooth-law kernel variants compute what the general functions compute, bit for bit.

``kernel.reference_functions`` hands a run without the exact stick-slip law the ``*_smooth`` /
``jump_bilateral`` variants, whose stick-slip, analysis-path and re-tension branches numba
prunes at compile time (``benchmarks/compile_profile.py`` shows what is then not compiled);
the branches they keep are the general functions' own code, so the numbers must not move.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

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


@njit(cache=True, error_model="numpy")
def _tangent_with_jacobian_array(t, Y, p, dYdt):
    """The tangent equations as they were before kernel._tangent_spring: the Jacobian as an
    array (the array LU), then J Phi and tr J in rhs_tangent's loop order."""
    k = (Y.size - 9) // 8
    J = np.empty((8, 8))
    qdd = np.empty(4)
    K._jacobian_arrays(t, Y[:8], p, J, qdd)
    for i in range(4):
        dYdt[i] = Y[4 + i]
        dYdt[4 + i] = qdd[i]
    tr = 0.0
    for i in range(8):
        tr += J[i, i]
        for c in range(k):
            acc = 0.0
            for j in range(8):
                acc += J[i, j] * Y[8 + j * k + c]
            dYdt[8 + i * k + c] = acc
    dYdt[Y.size - 1] = tr


@pytest.mark.parametrize("k", [1, 8])
def test_tangent_equations_without_the_jacobian_array_are_bit_identical(k):
    sc = load_scenario("fig09_bifurcation")
    p = pack(sc).p
    p[P.ANALYSIS_PATH] = 1.0
    rng = np.random.default_rng(7)
    for _ in range(300):
        Y = np.zeros(K.tangent_size(k))
        Y[:8] = np.array(sc.initial_state(), dtype=float) + 0.3 * rng.standard_normal(8)
        Y[8:8 + 8 * k] = rng.standard_normal(8 * k)
        t = float(rng.uniform(0.0, 100.0))
        got, ref = np.empty(Y.size), np.empty(Y.size)
        K.rhs_tangent(t, Y, p, 0, got)
        _tangent_with_jacobian_array(t, Y, p, ref)
        np.testing.assert_array_equal(got, ref)
