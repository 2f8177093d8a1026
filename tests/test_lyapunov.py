"""QR Lyapunov spectra and the Kaplan-Yorke dimension against systems with known spectra."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.stats import ortho_group

from pendulab.analysis.kaplan_yorke import kaplan_yorke_dimension
from pendulab.analysis.lyapunov import (
    LyapunovResult,
    lyapunov_from_tangent_flow,
    lyapunov_spectrum,
    lyapunov_spectrum_map,
)

SIGMA, RHO, BETA = 10.0, 28.0, 8.0 / 3.0
HENON_A, HENON_B = 1.4, 0.3


def lorenz(t: float, y: np.ndarray) -> np.ndarray:
    x, yy, z = y
    return np.array([SIGMA * (yy - x), x * (RHO - z) - yy, x * yy - BETA * z])


def lorenz_jac(t: float, y: np.ndarray) -> np.ndarray:
    x, yy, z = y
    return np.array([[-SIGMA, SIGMA, 0.0], [RHO - z, -1.0, -x], [yy, x, -BETA]])


def henon(x: np.ndarray) -> np.ndarray:
    return np.array([1.0 - HENON_A * x[0] * x[0] + x[1], HENON_B * x[0]])


def henon_jac(x: np.ndarray) -> np.ndarray:
    return np.array([[-2.0 * HENON_A * x[0], 1.0], [HENON_B, 0.0]])


def linear_spectrum(a: np.ndarray, **kwargs) -> LyapunovResult:
    n = a.shape[0]
    return lyapunov_spectrum(
        lambda t, y: a @ y, lambda t, y: a, np.ones(n), t_total=50.0, transient=30.0, **kwargs
    )


# --- linear flows: the exponents are the real parts of the eigenvalues -------------------------


def test_linear_diagonalisable_non_normal() -> None:
    # A non-orthogonal eigenbasis makes the flow non-normal: the QR basis has to converge to the
    # Schur vectors during the transient, which a diagonal A would not exercise.
    rng = np.random.default_rng(3)
    s = np.eye(3) + 0.5 * rng.standard_normal((3, 3))
    eig = np.array([0.5, -0.3, -1.2])
    a = s @ np.diag(eig) @ np.linalg.inv(s)
    res = linear_spectrum(a)
    expected = np.sort(np.linalg.eigvals(a).real)[::-1]
    np.testing.assert_allclose(res.exponents, expected, rtol=1e-3)
    assert res.sum == pytest.approx(np.trace(a), abs=1e-7)


def test_linear_rotation_and_decay() -> None:
    # A decaying rotation (complex pair -0.2 +- 3i) next to an expanding direction, in rotated
    # coordinates: the pair's two exponents are both -0.2, not its imaginary part.
    block = np.array([[-0.2, 3.0, 0.0], [-3.0, -0.2, 0.0], [0.0, 0.0, 0.4]])
    u = ortho_group.rvs(3, random_state=7)
    a = u @ block @ u.T
    res = linear_spectrum(a)
    expected = np.sort(np.linalg.eigvals(a).real)[::-1]
    np.testing.assert_allclose(expected, [0.4, -0.2, -0.2], atol=1e-12)
    np.testing.assert_allclose(res.exponents, expected, rtol=1e-3)


def test_linear_leading_exponents_only() -> None:
    a = np.diag([-1.0, 0.7, -0.1, -3.0])
    res = linear_spectrum(a, n_exponents=2, atol=np.full(4, 1e-9))
    np.testing.assert_allclose(res.exponents, [0.7, -0.1], rtol=1e-3)
    assert res.final_basis.shape == (4, 2)
    np.testing.assert_allclose(res.final_basis.T @ res.final_basis, np.eye(2), atol=1e-12)


def test_transient_is_not_averaged() -> None:
    # dt-wise the linear flow is exact, so the running estimate after the transient must start
    # at (almost) the true value; accumulating during the transient would show the alignment.
    rng = np.random.default_rng(5)
    s = np.eye(2) + rng.standard_normal((2, 2))
    a = s @ np.diag([0.3, -2.0]) @ np.linalg.inv(s)
    res = linear_spectrum(a)
    np.testing.assert_allclose(res.running[0], [0.3, -2.0], rtol=1e-4)
    no_transient = lyapunov_spectrum(lambda t, y: a @ y, lambda t, y: a, [1.0, 1.0], 0.1)
    assert not np.allclose(no_transient.running[0], [0.3, -2.0], rtol=1e-2)


def test_rejects_bad_arguments() -> None:
    a = np.eye(2)
    with pytest.raises(ValueError):
        lyapunov_spectrum(lambda t, y: a @ y, lambda t, y: a, [1.0, 1.0], t_total=0.01)
    with pytest.raises(ValueError):
        lyapunov_spectrum(lambda t, y: a @ y, lambda t, y: a, [1.0, 1.0], 1.0, n_exponents=3)
    with pytest.raises(ValueError):
        lyapunov_spectrum(lambda t, y: a @ y, lambda t, y: a, [1.0, 1.0], 1.0, atol=[1e-9] * 3)


# --- the caller-supplied tangent integrator shares the QR loop ---------------------------------


def test_tangent_flow_matches_solve_ivp() -> None:
    # An exact propagator expm(A dt) stands in for a compiled integrator.
    a = np.array([[0.1, 2.0], [-0.5, -1.0]])
    dt = 0.25
    prop = expm(a * dt)

    def advance(t: float, y: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return prop @ y, prop @ q

    res = lyapunov_from_tangent_flow(advance, [1.0, 0.0], 2, 2, 40.0, dt, 20.0)
    ref = lyapunov_spectrum(
        lambda t, y: a @ y, lambda t, y: a, [1.0, 0.0], 40.0, dt=dt, transient=20.0
    )
    np.testing.assert_allclose(res.exponents, ref.exponents, atol=1e-7)
    assert res.t_total == pytest.approx(40.0)
    assert res.times.shape == (160,) and res.running.shape == (160, 2)


# --- Lorenz at T = 1000 ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def lorenz_result() -> tuple[LyapunovResult, float]:
    start = time.perf_counter()
    res = lyapunov_spectrum(lorenz, lorenz_jac, [1.0, 1.0, 1.0], t_total=1000.0, transient=50.0)
    return res, time.perf_counter() - start


def test_lorenz_spectrum(lorenz_result: tuple[LyapunovResult, float]) -> None:
    res, wall = lorenz_result
    lam1, lam2, lam3 = res.exponents
    assert lam1 == pytest.approx(0.9056, abs=0.02)
    assert abs(lam2) < 0.005
    assert lam3 == pytest.approx(-14.572, abs=0.03)
    assert res.kaplan_yorke == pytest.approx(2.062, abs=0.003)
    assert res.t_total == pytest.approx(1000.0) and res.dt == pytest.approx(0.1)
    print(f"Lorenz T=1000: {res.exponents} +- {res.error}, D_KY {res.kaplan_yorke}, {wall:.1f} s")


def test_lorenz_sum_is_trace(lorenz_result: tuple[LyapunovResult, float]) -> None:
    # tr J = -(sigma + 1 + beta) everywhere, so the sum is exact at any averaging time.
    res, _ = lorenz_result
    assert res.sum == pytest.approx(-(SIGMA + 1.0 + BETA), abs=1e-5)
    np.testing.assert_allclose(res.running.sum(axis=1), -(SIGMA + 1.0 + BETA), atol=1e-5)


def test_lorenz_error_and_history(lorenz_result: tuple[LyapunovResult, float]) -> None:
    res, _ = lorenz_result
    assert np.all(res.error > 0.0) and np.all(res.error < 0.05)
    # The block error must describe the actual deviation from the literature values.
    assert np.all(np.abs(res.exponents - [0.9056, 0.0, -14.572]) < 5.0 * res.error + 1e-3)
    np.testing.assert_allclose(res.running[-1], res.exponents, rtol=1e-12)
    assert res.times[-1] == pytest.approx(res.t_total)
    assert np.all(np.isfinite(res.final_state)) and 5.0 < res.final_state[2] < 50.0


# --- Henon map -------------------------------------------------------------------------------


def test_henon_spectrum() -> None:
    res = lyapunov_spectrum_map(henon, henon_jac, [0.1, 0.1], n_iter=100_000, transient=1000)
    assert res.exponents[0] == pytest.approx(0.4192, abs=0.003)
    # |det J| = b at every point, so the sum is ln b up to rounding.
    assert res.sum == pytest.approx(math.log(HENON_B), abs=1e-10)
    assert res.kaplan_yorke == pytest.approx(1 + 0.4192 / 1.6232, abs=0.003)


# --- Kaplan-Yorke ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("exponents", "expected"),
    [
        ([-0.1, -2.0, -3.0], 0.0),  # stable fixed point
        ([0.5, 0.2, 0.1], 3.0),  # never contracts
        ([1.0, -1.0], 2.0),  # exactly zero sum counts as non-negative
        ([0.0, -1.0], 1.0),
        ([1.0, -1.0, -1.0], 2.0),
        ([0.0, 0.0, 0.0], 3.0),
        ([0.7], 1.0),
        ([-0.7], 0.0),
        ([0.0], 1.0),
        ([-14.572, 0.0, 0.9056], 2.0 + 0.9056 / 14.572),  # unsorted input
        ([0.4192, -1.6232], 1.0 + 0.4192 / 1.6232),
        ([2.0, 1.0, -4.0, -1.0], 3.0 + 2.0 / 4.0),  # sorted: 2, 1, -1, -4
    ],
)
def test_kaplan_yorke_cases(exponents: list[float], expected: float) -> None:
    assert kaplan_yorke_dimension(exponents) == pytest.approx(expected, abs=1e-12)


def test_kaplan_yorke_rejects_empty_and_nan() -> None:
    with pytest.raises(ValueError):
        kaplan_yorke_dimension([])
    with pytest.raises(ValueError):
        kaplan_yorke_dimension([0.1, np.nan])


spectra = st.lists(
    st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False), min_size=1, max_size=8
)


@settings(max_examples=200, deadline=None)
@given(spectra)
def test_kaplan_yorke_bounds_and_order(lam: list[float]) -> None:
    d = kaplan_yorke_dimension(lam)
    assert 0.0 <= d <= len(lam)
    assert d == kaplan_yorke_dimension(lam[::-1])
    if max(lam) < 0.0:
        assert d == 0.0
    # At least as many dimensions as non-negative exponents ... (expanding/neutral directions)
    assert d >= sum(x >= 0.0 for x in lam) - 1e-9


@settings(max_examples=200, deadline=None)
@given(spectra, st.data())
def test_kaplan_yorke_monotone(lam: list[float], data: st.DataObject) -> None:
    # Raising any exponent cannot lower the dimension; scaling all by c > 0 leaves it unchanged.
    i = data.draw(st.integers(0, len(lam) - 1))
    delta = data.draw(st.floats(0.0, 50.0))
    raised = list(lam)
    raised[i] += delta
    assert kaplan_yorke_dimension(raised) >= kaplan_yorke_dimension(lam) - 1e-9
    c = data.draw(st.floats(0.01, 100.0))
    assert kaplan_yorke_dimension(np.multiply(lam, c)) == pytest.approx(
        kaplan_yorke_dimension(lam), abs=1e-9
    )
