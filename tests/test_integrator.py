"""The compiled Runge-Kutta integrator against scipy (the library it replaces) and exact solutions.

Every system is a tiny module-level ``@njit(cache=True)`` function, as the reference model's are,
so that the kernel's on-disk cache (typed on first-class function types, not on dispatchers) is
exercised the way the backend uses it.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit
from scipy.integrate import solve_ivp

from pendulab.integrator import dopri as I
from pendulab.integrator import tableaus as T

METHOD_PAIRS = [("dopri5", "RK45"), ("dop853", "DOP853")]
STAGES = {"RK45": 6, "DOP853": 12}
GRAVITY = 9.81


# --- systems --------------------------------------------------------------------------------


@njit(cache=True)
def van_der_pol(t, y, p, mode, dydt):
    dydt[0] = y[1]
    dydt[1] = p[0] * (1.0 - y[0] * y[0]) * y[1] - y[0]


@njit(cache=True)
def linear(t, y, p, mode, dydt):
    # dy/dt = M y with M = p reshaped row-major (n x n).
    n = y.size
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += p[i * n + j] * y[j]
        dydt[i] = acc


@njit(cache=True)
def ball(t, y, p, mode, dydt):
    dydt[0] = y[1]
    dydt[1] = -p[0]


@njit(cache=True)
def ball_floor(t, y, p, mode, g):
    g[0] = y[0]


@njit(cache=True)
def ball_impact(t, y, p, mode, k):
    # Restitution p[1]; mode counts the bounces; stop with status 7 after p[2] bounces.
    y[1] = -p[1] * y[1]
    if mode + 1 >= p[2]:
        return -7
    return mode + 1


@njit(cache=True)
def position_event(t, y, p, mode, g):
    g[0] = y[0]


@njit(cache=True)
def keep_mode(t, y, p, mode, k):
    return mode


@njit(cache=True)
def nan_after_half(t, y, p, mode, dydt):
    dydt[0] = np.nan if t > 0.5 else -y[0]


@njit(cache=True)
def square(t, y, p, mode, dydt):
    dydt[0] = y[0] * y[0]


# --- helpers --------------------------------------------------------------------------------


def scaled_error(y, y_true, rtol, atol):
    """scipy test_ivp's compute_error: RMS over components of (y - y_true) / (atol + rtol |y|)."""
    e = (y - y_true) / (atol + rtol * np.abs(y_true))
    return np.sqrt(np.sum(e**2, axis=-1) / e.shape[-1])


def amplitude_error(y, y_true, rtol, atol):
    """Like scaled_error, but relative to the size of the whole state at each time.

    An oscillating component crosses zero, where atol + rtol |y_i| would ask for an absolute
    accuracy that no error-per-step control promises (scipy's solvers miss it the same way).
    """
    size = np.linalg.norm(y_true, axis=-1, keepdims=True)
    return np.abs(y - y_true) / (atol + rtol * size)


def vdp_py(t, y):
    return [y[1], (1.0 - y[0] ** 2) * y[1] - y[0]]


LINEAR_M = np.array([[-0.5, 2.0, 0.0], [-2.0, -0.5, 0.3], [0.0, -0.3, -0.1]])


def linear_py(t, y):
    return LINEAR_M @ y


# --- tableaus -------------------------------------------------------------------------------


def test_tableaus_are_scipys_bit_for_bit():
    from scipy.integrate._ivp import dop853_coefficients as D
    from scipy.integrate._ivp import rk

    assert np.array_equal(T.DOPRI5_A[:6, :5], rk.RK45.A)
    assert np.array_equal(T.DOPRI5_A[6, :6], rk.RK45.B)
    assert np.array_equal(T.DOPRI5_B, rk.RK45.B)
    assert np.array_equal(T.DOPRI5_C[:6], rk.RK45.C)
    assert np.array_equal(T.DOPRI5_E, rk.RK45.E)
    assert np.array_equal(T.DOPRI5_P, rk.RK45.P)
    for name in ["A", "B", "C", "E3", "E5", "D"]:
        assert np.array_equal(getattr(T, "DOP853_" + name), getattr(D, name)), name


# --- (1) same steps and solution as solve_ivp ------------------------------------------------


@pytest.mark.parametrize("method,scipy_method", METHOD_PAIRS)
@pytest.mark.parametrize(
    "system,y0,p,t_end",
    [
        ("vdp", [2.0, 0.0], [1.0], 8.0),
        ("linear", [1.0, 0.5, -0.25], LINEAR_M.ravel(), 5.0),
    ],
)
@pytest.mark.parametrize("rtol,atol", [(1e-6, 1e-9), (1e-10, 1e-12)])
def test_same_steps_and_solution_as_solve_ivp(
    method, scipy_method, system, y0, p, t_end, rtol, atol
):
    fun_py, fun = (vdp_py, van_der_pol) if system == "vdp" else (linear_py, linear)
    ref = solve_ivp(fun_py, (0.0, t_end), y0, method=scipy_method, rtol=rtol, atol=atol)
    n_steps = ref.t.size - 1
    n_attempts, rest = divmod(ref.nfev - 2, STAGES[scipy_method])
    assert rest == 0
    # Same step count: the error estimate is a sum with heavy cancellation, and numpy's BLAS sums
    # in another order, so step sizes agree to ~1e-8 relative, not to the bit; the counts and
    # the solution agree. t_eval = [t_end] needs no dense output, so n_rhs is scipy's nfev.
    res = I.solve(fun, 0.0, y0, [t_end], p, method=method, rtol=rtol, atol=atol)
    assert res.status == I.COMPLETED
    assert res.n_accepted == n_steps
    assert res.n_rejected == n_attempts - n_steps
    assert res.n_rhs == ref.nfev
    np.testing.assert_allclose(res.y[-1], ref.y[:, -1], rtol=1e-12, atol=1e-12)

    # Dense output between the steps agrees with scipy's interpolants.
    t_eval = np.linspace(0.0, t_end, 37)
    ref_d = solve_ivp(
        fun_py, (0.0, t_end), y0, method=scipy_method, rtol=rtol, atol=atol, t_eval=t_eval
    )
    res_d = I.solve(fun, 0.0, y0, t_eval, p, method=method, rtol=rtol, atol=atol)
    np.testing.assert_allclose(res_d.y, ref_d.y.T, rtol=1e-12, atol=1e-12)
    assert res_d.n_accepted == n_steps
    # scipy also builds DOP853's interpolant for a step whose only output is its end point.
    assert 0 <= ref_d.nfev - res_d.n_rhs <= 6 * (scipy_method == "DOP853")


def test_atol_array_matches_scipy():
    atol = np.array([1e-9, 1e-6, 1e-3])
    y0 = [1.0, 0.5, -0.25]
    ref = solve_ivp(linear_py, (0.0, 5.0), y0, rtol=1e-6, atol=atol)
    res = I.solve(linear, 0.0, y0, [5.0], LINEAR_M.ravel(), rtol=1e-6, atol=atol)
    assert res.n_rhs == ref.nfev
    np.testing.assert_allclose(res.y[-1], ref.y[:, -1], rtol=1e-12, atol=1e-12)


def test_first_and_max_step_follow_scipy():
    y0 = [2.0, 0.0]
    ref = solve_ivp(vdp_py, (0.0, 4.0), y0, rtol=1e-6, atol=1e-9, first_step=1e-3, max_step=0.05)
    res = I.solve(
        van_der_pol, 0.0, y0, [4.0], [1.0], rtol=1e-6, atol=1e-9, first_step=1e-3, max_step=0.05
    )
    assert res.n_rhs == ref.nfev
    assert res.n_accepted == ref.t.size - 1
    np.testing.assert_allclose(res.y[-1], ref.y[:, -1], rtol=1e-12, atol=1e-12)


# --- (2) and (3) analytic solutions, at step ends and on the dense output --------------------


@pytest.mark.parametrize("method", ["dopri5", "dop853"])
@pytest.mark.parametrize("rtol,atol", [(1e-3, 1e-6), (1e-6, 1e-9), (1e-9, 1e-12)])
def test_exponential_decay_and_oscillator(method, rtol, atol):
    t_eval = np.linspace(0.0, 3.0, 101)  # mostly between steps: the dense output is tested
    decay = I.solve(linear, 0.0, [1.0], t_eval, [-0.7], method=method, rtol=rtol, atol=atol)
    exact = np.exp(-0.7 * t_eval)[:, None]
    assert np.all(scaled_error(decay.y, exact, rtol, atol) < 5)

    w = 2.0
    osc = I.solve(
        linear,
        0.0,
        [1.0, 0.0],
        t_eval,
        [0.0, 1.0, -(w**2), 0.0],
        method=method,
        rtol=rtol,
        atol=atol,
    )
    exact = np.column_stack([np.cos(w * t_eval), -w * np.sin(w * t_eval)])
    assert np.all(amplitude_error(osc.y, exact, rtol, atol) < 5)
    assert np.array_equal(osc.mode, np.zeros(t_eval.size, dtype=np.int64))


@pytest.mark.parametrize("method", ["dopri5", "dop853"])
def test_dense_output_is_accurate_inside_long_steps(method):
    # Loose tolerance -> few long steps; the interpolant must still be accurate to the tolerance.
    rtol, atol = 1e-5, 1e-8
    t_eval = np.linspace(0.0, 6.0, 601)
    res = I.solve(
        linear, 0.0, [1.0, 0.0], t_eval, [0.0, 1.0, -1.0, 0.0], method=method, rtol=rtol, atol=atol
    )
    assert res.n_accepted < 60
    exact = np.column_stack([np.cos(t_eval), -np.sin(t_eval)])
    assert np.all(amplitude_error(res.y, exact, rtol, atol) < 5)


# --- (4) events ----------------------------------------------------------------------------


def bounce_times(h0, restitution, n):
    """Impact times and impact speeds of a ball dropped from rest at height h0."""
    v = math.sqrt(2 * GRAVITY * h0)
    t = v / GRAVITY
    times, speeds = [t], [v]
    for _ in range(n - 1):
        v *= restitution
        t += 2 * v / GRAVITY
        times.append(t)
        speeds.append(v)
    return np.array(times), np.array(speeds)


@pytest.mark.parametrize("method", ["dopri5", "dop853"])
def test_bouncing_ball_terminal(method):
    h0, e, n = 1.0, 0.8, 5
    times, speeds = bounce_times(h0, e, n)
    t_eval = np.linspace(0.0, 10.0, 201)
    res = I.solve(
        ball,
        0.0,
        [h0, 0.0],
        t_eval,
        [GRAVITY, e, n],
        events=ball_floor,
        jump=ball_impact,
        max_steps=10_000,
        n_events=1,
        directions=[-1],
        method=method,
        rtol=1e-8,
        atol=1e-10,
    )
    assert res.status == 7
    assert res.n_events_located == n
    # A parabola is integrated exactly, so the times are the root finder's: a few ulp.
    np.testing.assert_allclose(res.event_t, times, rtol=1e-13)
    assert np.array_equal(res.event_index, np.zeros(n, dtype=np.int64))
    # Located on the pre-crossing side: the ball is never below the floor at an impact.
    assert np.all(res.event_y[:, 0] >= 0) and np.all(res.event_y[:, 0] < 1e-12)
    np.testing.assert_allclose(res.event_y[:, 1], -speeds, rtol=1e-12)
    assert res.t_final == res.event_t[-1]
    np.testing.assert_allclose(res.y_final[1], e * speeds[-1], rtol=1e-12)  # after the jump
    assert res.t.size == np.searchsorted(t_eval, times[-1], side="right")
    assert np.array_equal(res.mode, np.searchsorted(times, res.t, side="left"))


def test_bouncing_ball_non_terminal_modes_and_full_log():
    h0, e, n_bounces = 1.0, 0.7, 6
    times, _ = bounce_times(h0, e, n_bounces)
    t_end = 0.5 * (times[-1] + times[-2])  # between the last two of the six bounces
    t_eval = np.linspace(0.0, t_end, 97)
    res = I.solve(
        ball,
        0.0,
        [h0, 0.0],
        t_eval,
        [GRAVITY, e, 1e9],
        events=ball_floor,
        jump=ball_impact,
        max_steps=10_000,
        n_events=1,
        directions=[-1],
        rtol=1e-9,
        atol=1e-12,
        event_capacity=3,
    )
    assert res.status == I.COMPLETED
    assert res.n_events_located == n_bounces - 1
    np.testing.assert_allclose(res.event_t, times[:3], rtol=1e-13)  # only 3 fit in the log
    assert res.mode_final == n_bounces - 1
    # The mode at each output is the number of bounces before it.
    assert np.array_equal(res.mode, np.searchsorted(times, t_eval))
    # Between bounces the state is the exact free flight from the last impact.
    i = 60
    k = res.mode[i]
    t_imp = times[k - 1]
    v_up = e**k * math.sqrt(2 * GRAVITY * h0)
    dt = t_eval[i] - t_imp
    np.testing.assert_allclose(
        res.y[i], [v_up * dt - GRAVITY * dt**2 / 2, v_up - GRAVITY * dt], rtol=1e-10, atol=1e-12
    )


@pytest.mark.parametrize("direction", [1, -1, 0])
def test_direction_filtering_and_no_double_firing(direction):
    # x = cos t: zeros at pi/2 (falling) and 3 pi/2 (rising), every 2 pi.
    t_end = 20.0
    res = I.solve(
        linear,
        0.0,
        [1.0, 0.0],
        [t_end],
        [0.0, 1.0, -1.0, 0.0],
        events=position_event,
        jump=keep_mode,
        n_events=1,
        directions=[direction],
        rtol=1e-11,
        atol=1e-13,
        max_steps=10_000,  # a re-firing event fails fast instead of looping
    )
    zeros = np.pi / 2 + np.pi * np.arange(8)
    zeros = zeros[zeros < t_end]
    rising = np.array([math.sin(z) < 0 for z in zeros])
    expected = {1: zeros[rising], -1: zeros[~rising], 0: zeros}[direction]
    assert res.status == I.COMPLETED
    assert res.n_events_located == expected.size
    np.testing.assert_allclose(res.event_t, expected, rtol=1e-9)


def test_event_at_step_end_and_start_fires_once():
    # max_step = pi/2 / 3 puts step ends (up to rounding) on the zeros of cos t.
    res = I.solve(
        linear,
        0.0,
        [1.0, 0.0],
        [7.0],
        [0.0, 1.0, -1.0, 0.0],
        events=position_event,
        jump=keep_mode,
        n_events=1,
        rtol=1e-12,
        atol=1e-14,
        first_step=np.pi / 6,
        max_step=np.pi / 6,
        max_steps=10_000,
    )
    np.testing.assert_allclose(res.event_t, np.pi / 2 + np.pi * np.arange(2), rtol=1e-10)


# --- (5) land_on_eval ------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["dopri5", "dop853"])
def test_land_on_eval_lands_exactly(method):
    t_eval = np.linspace(0.0, 12.0, 25)
    kw = dict(p=[1.0], method=method, rtol=1e-7, atol=1e-9, land_on_eval=True)
    full = I.solve(van_der_pol, 0.0, [2.0, 0.0], t_eval, **kw)
    assert full.status == I.COMPLETED and full.t.size == t_eval.size
    # The step sequence up to a sample does not depend on later samples, so integrating TO each
    # sample alone must give the sample bit for bit: the output is a step end, not interpolated.
    for i in [3, 11, 24]:
        part = I.solve(van_der_pol, 0.0, [2.0, 0.0], t_eval[: i + 1], **kw)
        assert part.t_final == t_eval[i]
        assert np.array_equal(part.y_final, full.y[i])
    ref = solve_ivp(vdp_py, (0, 12.0), [2.0, 0.0], rtol=1e-10, atol=1e-12, t_eval=t_eval)
    np.testing.assert_allclose(full.y, ref.y.T, rtol=0, atol=1e-4)


def test_land_on_eval_keeps_the_unclipped_step():
    # max_step = 0.1 on a slow system makes every natural step 0.1; samples 0.1 + 1e-7 apart
    # leave a clipped remainder of 1e-7 before each sample. Growing back from 1e-7 by MAX_FACTOR
    # would cost ~6 steps per sample; keeping the unclipped proposal costs two.
    t_eval = (0.1 + 1e-7) * np.arange(1, 41)
    res = I.solve(
        linear, 0.0, [1.0], t_eval, [-0.01], rtol=1e-3, atol=1e-6, max_step=0.1, land_on_eval=True
    )
    assert res.status == I.COMPLETED
    np.testing.assert_allclose(res.y[:, 0], np.exp(-0.01 * t_eval), rtol=1e-6)
    assert res.n_accepted <= 2 * t_eval.size + 8


# --- (6) divergence and other failures -------------------------------------------------------


def test_nan_rhs_stops_cleanly_as_diverged():
    res = I.solve(nan_after_half, 0.0, [1.0], [0.0, 1.0, 2.0])
    assert res.status == I.DIVERGED and not res.success
    assert 0.4 < res.t_final <= 0.5
    assert np.all(np.isfinite(res.y_final))
    assert res.n_rhs < 2000
    assert res.t.size == 1  # only t = 0 was reached


def test_finite_time_blow_up_does_not_hang():
    # y' = y^2, y(0) = 1 blows up at t = 1.
    res = I.solve(square, 0.0, [1.0], [2.0], rtol=1e-6, atol=1e-9)
    assert res.status in (I.DIVERGED, I.STEP_TOO_SMALL)
    assert abs(res.t_final - 1.0) < 1e-3
    assert res.n_rhs < 100_000


def test_non_finite_start_and_max_steps():
    assert I.solve(linear, 0.0, [np.nan], [1.0], [-1.0]).status == I.DIVERGED
    assert I.solve(nan_after_half, 1.0, [1.0], [2.0]).status == I.DIVERGED
    res = I.solve(van_der_pol, 0.0, [2.0, 0.0], [10.0], [1.0], max_steps=5)
    assert res.status == I.MAX_STEPS and res.n_accepted == 5 and res.t_final < 10.0


def test_input_checks():
    with pytest.raises(ValueError, match="sorted"):
        I.solve(linear, 0.0, [1.0], [1.0, 0.5], [-1.0])
    with pytest.raises(ValueError, match="before t0"):
        I.solve(linear, 1.0, [1.0], [0.5], [-1.0])
    with pytest.raises(ValueError, match="method"):
        I.solve(linear, 0.0, [1.0], [1.0], [-1.0], method="euler")
    with pytest.raises(ValueError, match="atol"):
        I.solve(linear, 0.0, [1.0], [1.0], [-1.0], atol=[1e-6, 1e-6])


def test_t_eval_at_t0_only():
    res = I.solve(linear, 0.0, [1.0], [0.0, 0.0], [-1.0])
    assert res.status == I.COMPLETED and res.n_rhs == 0
    assert np.array_equal(res.y, [[1.0], [1.0]])


# --- (7) determinism -----------------------------------------------------------------------


def test_runs_are_bit_identical():
    args = (ball, 0.0, [1.0, 0.3], np.linspace(0.0, 4.0, 50), [GRAVITY, 0.9, 1e9])
    kw = dict(events=ball_floor, jump=ball_impact, n_events=1, directions=[-1], method="dop853")
    a = I.solve(*args, **kw)
    b = I.solve(*args, **kw)
    for name in ["y", "mode", "y_final", "event_t", "event_y", "event_index"]:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert (a.n_rhs, a.t_final) == (b.n_rhs, b.t_final)


# --- (8) property: random tolerances and initial values --------------------------------------


@settings(max_examples=25, deadline=None)
@given(
    rtol_exp=st.floats(-10, -3),
    atol_exp=st.floats(-12, -4),
    y0=st.lists(st.floats(-10, 10), min_size=2, max_size=2),
    method=st.sampled_from(["dopri5", "dop853"]),
)
def test_linear_system_within_scaled_error(rtol_exp, atol_exp, y0, method):
    # Damped oscillator x'' + 2 z w x' + w^2 x = 0, solved exactly by its eigenvalues.
    w, z = 1.5, 0.1
    M = np.array([[0.0, 1.0], [-(w**2), -2 * z * w]])
    rtol, atol = 10.0**rtol_exp, 10.0**atol_exp
    t_eval = np.linspace(0.0, 3.0, 11)
    res = I.solve(linear, 0.0, y0, t_eval, M.ravel(), method=method, rtol=rtol, atol=atol)
    lam, V = np.linalg.eig(M)
    c = np.linalg.solve(V, np.asarray(y0, dtype=complex))
    exact = np.real((V[None, :, :] * (c * np.exp(np.outer(t_eval, lam)))[:, None, :]).sum(-1))
    assert res.status == I.COMPLETED
    assert np.all(amplitude_error(res.y, exact, rtol, atol) < 5)


# --- caching --------------------------------------------------------------------------------


def test_kernel_cache_is_reused_by_a_new_process():
    # The reason for the first-class function signature: dispatcher arguments would make every
    # process recompile (~10 s) and add a file to the cache index.
    I.solve(linear, 0.0, [1.0], [1.0], [-1.0])  # this process compiled or loaded it already
    cache_dir = Path(I.__file__).parent / "__pycache__"
    before = sorted(cache_dir.glob("dopri._make_integrate.locals._integrate_impl-*.nbc"))
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]); import test_integrator as T; "
        "from pendulab.integrator import dopri as I; "
        "I.solve(T.linear, 0.0, [1.0], [1.0], [-1.0]); s = I.kernel().stats; "
        "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(Path(__file__).parent)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    hits, misses = map(int, out.stdout.split()[-2:])
    assert (hits, misses) == (1, 0)
    assert sorted(cache_dir.glob("dopri._make_integrate.locals._integrate_impl-*.nbc")) == before


# --- the rig's door -------------------------------------------------------------------------


def test_rig_door_takes_keywords_after_the_first_three():
    import pendulab
    from pendulab.integrator.rig import integrate_rig

    sc = pendulab.load_scenario("conservative:quick")
    with pytest.raises(TypeError):
        integrate_rig(sc, [0.0, 0.1], None, 0.0)


def test_status_names_of_the_kernel_codes():
    from pendulab.integrator.rig import status_name
    from pendulab.models import kernel as K

    assert status_name(I.COMPLETED) == "completed"
    assert status_name(K.STATUS_L1_LOWER) == "l1_lower_bound"
    assert status_name(K.STATUS_L1_UPPER) == "l1_upper_bound"
    assert status_name(I.DIVERGED) == "diverged"
    for code in (I.MAX_STEPS, I.STEP_TOO_SMALL, 7):
        assert status_name(code).startswith("failed: ")


def test_rig_door_accepts_read_only_output_times():
    """simulate(sc, t_eval=traj.time.values) hands in a read-only array (it once raised a
    numba TypeError: the kernel's signature takes writable arrays)."""
    import pendulab
    from pendulab.integrator.rig import integrate_rig

    sc = pendulab.load_scenario("conservative:quick")
    t = np.linspace(0.0, 0.5, 6)
    t.flags.writeable = False
    run = integrate_rig(sc, t)
    assert run.completed and run.t.size == 6
    ds = pendulab.simulate(sc, t_eval=t)
    np.testing.assert_array_equal(ds["l1"].values, run.y[:, 0])


def test_rig_tangents_are_the_flow_derivative_and_obey_liouville():
    import pendulab
    from pendulab.integrator.rig import integrate_rig

    # frictionless: tanh(v / 1e-4) makes the flow nearly non-smooth where l1' changes sign,
    # too sharp for a finite difference
    sc = pendulab.load_scenario("fig09_bifurcation", {"friction.model": "none"})
    y0 = np.array(sc.initial_state())
    kw = {"t0": 0.0, "rtol": 1e-11, "atol": 1e-11, "analysis": True}
    run = integrate_rig(sc, [0.5], y0, tangents=8, **kw)
    assert run.completed and run.tangents.shape == (1, 8, 8)
    np.testing.assert_array_equal(run.tangents[-1], run.tangents_final)
    # Liouville: det Phi(t) = exp(integral of tr J), both from the one run
    assert np.linalg.det(run.tangents_final) == pytest.approx(np.exp(run.trace_integral),
                                                               rel=1e-6)
    for j in (0, 2, 6):
        h = 1e-6
        yp, ym = y0.copy(), y0.copy()
        yp[j] += h
        ym[j] -= h
        fd = (integrate_rig(sc, [0.5], yp, **kw).y_final[:8]
              - integrate_rig(sc, [0.5], ym, **kw).y_final[:8]) / (2 * h)
        np.testing.assert_allclose(run.tangents_final[:, j], fd, rtol=1e-4,
                                   atol=1e-5 * np.max(np.abs(fd)))
    # state-only step control: the same state path to tolerance, the tangents follow it
    loose = integrate_rig(sc, [0.5], y0, tangents=2, tangent_control=False, **kw)
    np.testing.assert_allclose(loose.y_final, run.y_final, atol=1e-8)
    np.testing.assert_allclose(loose.tangents_final, run.tangents_final[:, :2], rtol=1e-5,
                               atol=1e-6)
