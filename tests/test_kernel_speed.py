"""The fast forms of the analysis path compute the same numbers as the array form, bit for bit.

The Fig. 9 orbits amplify one ulp into centimetres within a few hundred periods
(``kernel.rhs_analysis``), so a speed change of this path must not move a single bit:
``linalg.lu_solve4`` against ``lu_factor_inplace`` + ``lu_solve_inplace``, the scalar spring
form and the scenario-class form against the array form, at random states and over a whole
stroboscopic run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from pendulab import load_scenario
from pendulab.integrator.rig import integrate_rig, rig_equations
from pendulab.models import kernel as K
from pendulab.models import linalg as L
from pendulab.models import parameters as P
from pendulab.models.parameters import pack


def test_scalar_lu_is_bit_identical_to_the_array_lu():
    rng = np.random.default_rng(0)
    for trial in range(3000):
        A = rng.standard_normal((4, 4))
        if trial % 3 == 0:  # the mass matrix's structural zeros
            A[0, 2] = A[1, 3] = A[2, 0] = A[3, 1] = 0.0
        if trial % 5 == 0:  # zero multipliers and ties in the pivot search
            A[rng.integers(4), rng.integers(4)] = 0.0
            A[rng.integers(4), 0] = A[0, 0]
        b = rng.standard_normal(4)
        LU, x, piv = A.copy(), b.copy(), np.empty(4, dtype=np.int64)
        assert L.lu_factor_inplace(LU, 4, piv)
        L.lu_solve_inplace(LU, 4, piv, x)
        np.testing.assert_array_equal(np.array(L.lu_solve4(*A.ravel(), *b)), x)


def test_scalar_lu_of_a_singular_matrix_is_nan():
    A = np.eye(4)
    A[2, 2] = 0.0
    assert np.all(np.isnan(L.lu_solve4(*A.ravel(), 1.0, 1.0, 1.0, 1.0)))


@pytest.mark.parametrize("friction", ["coulomb_viscous", "none"])
def test_fast_analysis_rhs_is_bit_identical_to_the_array_form(friction):
    sc = load_scenario("fig09_bifurcation", {"friction.model": friction})
    p = pack(sc).p
    p[P.ANALYSIS_PATH] = 1.0
    fast = K.analysis_rhs(p)
    assert (fast is K.rhs_analysis_sine_tanh) == (friction == "coulomb_viscous")
    rng = np.random.default_rng(1)
    y0 = np.array(sc.initial_state(), dtype=float)
    for _ in range(2000):
        y = y0 + 0.3 * rng.standard_normal(8)
        t = float(rng.uniform(0.0, 100.0))
        ref, got, spring = np.empty(8), np.empty(8), np.empty(8)
        K._rhs_analysis_arrays(t, y, p, ref)
        fast(t, y, p, 0, got)
        K.rhs_analysis(t, y, p, 0, spring)
        np.testing.assert_array_equal(got, ref)
        np.testing.assert_array_equal(spring, ref)


@njit(cache=True, error_model="numpy")
def _array_form(t, y, p, mode, dydt):
    K._rhs_analysis_arrays(t, y, p, dydt)


def test_stroboscopic_run_takes_the_same_steps_as_the_array_form():
    sc = load_scenario("fig09_bifurcation", {"excitation.omega": 8.168})
    eq = rig_equations(sc, analysis=True)
    assert eq.rhs is K.rhs_analysis_sine_tanh
    t_eval = np.arange(1, 201) * (2.0 * math.pi / 8.168)
    fast = integrate_rig(sc, t_eval, land_on_eval=True, analysis=True)
    ref = integrate_rig(sc, t_eval, land_on_eval=True, analysis=True, rhs=_array_form)
    assert (fast.n_accepted, fast.n_rejected, fast.n_rhs) == (
        ref.n_accepted, ref.n_rejected, ref.n_rhs)
    np.testing.assert_array_equal(fast.y, ref.y)


def test_bound_events_see_the_slider_position_of_the_sine_excitation():
    from pendulab.models.rig_terms import excitation

    p = pack(load_scenario("fig09_bifurcation")).p
    for t in (0.0, 0.37, 12.5):
        assert K.slider_position(t, p) == excitation(t, p)[0]


def test_tangent_equations_reuse_the_jacobians_solve_bit_for_bit():
    sc = load_scenario("fig09_bifurcation")
    p = pack(sc).p
    p[P.ANALYSIS_PATH] = 1.0
    rng = np.random.default_rng(2)
    k = 3
    for _ in range(200):
        Y = np.zeros(K.tangent_size(k))
        Y[:8] = np.array(sc.initial_state(), dtype=float) + 0.3 * rng.standard_normal(8)
        Y[8:8 + 8 * k] = rng.standard_normal(8 * k)
        t = float(rng.uniform(0.0, 100.0))
        got = np.empty(Y.size)
        K.rhs_tangent(t, Y, p, 0, got)
        f, J = np.empty(8), np.empty((8, 8))
        K.rhs_analysis(t, Y[:8], p, 0, f)
        K.jacobian(t, Y[:8], p, J)
        np.testing.assert_array_equal(got[:8], f)
        assert got[-1] == sum(J[i, i] for i in range(8))


def test_scalar_lu_factors_solve_bit_identically_to_the_array_lu():
    rng = np.random.default_rng(3)
    for trial in range(2000):
        A = rng.standard_normal((4, 4))
        if trial % 3 == 0:
            A[0, 2] = A[1, 3] = A[2, 0] = A[3, 1] = 0.0
        if trial % 5 == 0:
            A[rng.integers(4), 0] = A[0, 0]
        LU, piv = A.copy(), np.empty(4, dtype=np.int64)
        assert L.lu_factor_inplace(LU, 4, piv)
        ok, rows, pv = L.lu_factor4(*A.ravel())
        assert ok
        for _ in range(3):
            b = rng.standard_normal(4)
            x = b.copy()
            L.lu_solve_inplace(LU, 4, piv, x)
            np.testing.assert_array_equal(np.array(L.lu_solve4_factored(rows, pv, *b)), x)


def test_scalar_spring_jacobian_is_bit_identical_to_the_array_form():
    sc = load_scenario("fig09_bifurcation")
    p = pack(sc).p
    p[P.ANALYSIS_PATH] = 1.0
    rng = np.random.default_rng(4)
    y0 = np.array(sc.initial_state(), dtype=float)
    for _ in range(1000):
        y = y0 + 0.3 * rng.standard_normal(8)
        t = float(rng.uniform(0.0, 100.0))
        J, Jref, q, qref = np.empty((8, 8)), np.empty((8, 8)), np.empty(4), np.empty(4)
        K._jacobian_spring(t, y, p, J, q)
        K._jacobian_arrays(t, y, p, Jref, qref)
        np.testing.assert_array_equal(J, Jref)
        np.testing.assert_array_equal(q, qref)


@pytest.mark.parametrize("section", [False, True])
def test_analysis_events_write_what_the_smooth_events_write(section):
    # the upper-bound value may be the cheaper Ln - s - f0 - l1 far from the bound: the same
    # sign there, and the exact value (so the same zero) within f0 of it
    sc = load_scenario("fig09_bifurcation")
    p = pack(sc).p
    p[P.ANALYSIS_PATH] = 1.0
    if section:
        p[P.SECTION_ON], p[P.SECTION_OFFSET] = 1.0, 0.3
        p[P.SECTION_NORMAL:P.SECTION_NORMAL + 8] = np.linspace(-1.0, 1.0, 8)
    _, events, _, _ = K.reference_functions(p)
    assert events is K.events_analysis
    top = p[P.LN] - p[P.S]
    f0 = p[P.EXC_PRM]
    rng = np.random.default_rng(5)
    near = 0
    for i in range(3000):
        y = np.array(sc.initial_state(), dtype=float) + 0.3 * rng.standard_normal(8)
        if i % 2:  # m1 within a few f0 of the upper bound
            y[0] = top + f0 * rng.uniform(-3.0, 3.0)
        t = float(rng.uniform(0.0, 1000.0))
        g_fast, g_ref = np.full(K.N_EVENTS, np.nan), np.full(K.N_EVENTS, np.nan)
        K.events_analysis(t, y, p, 0, g_fast)
        K.events_spring(t, y, p, 0, g_ref)
        up = K.EV_L1_UPPER
        others = [k for k in range(K.N_EVENTS) if k != up]
        np.testing.assert_array_equal(g_fast[others], g_ref[others])
        assert np.sign(g_fast[up]) == np.sign(g_ref[up])
        assert 0.0 < g_fast[up] <= g_ref[up] or g_fast[up] == g_ref[up]
        if y[0] > top - f0:
            near += 1
            assert g_fast[up] == g_ref[up]
    assert near > 500
