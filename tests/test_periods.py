"""Period detection, set distances and Poincare-section helpers on synthetic sequences."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy.integrate import solve_ivp
from scipy.spatial.distance import pdist

from pendulab.analysis.periods import (
    detect_period,
    recurrence_distance,
    recurrence_threshold,
    set_distance,
)
from pendulab.analysis.poincare import (
    Hyperplane,
    phase_plane_plot,
    poincare_plot,
    poincare_points_from_events,
)

GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def periodic(p: int, n: int = 400, noise: float = 1e-3, dim: int = 2, seed: int = 0) -> np.ndarray:
    """A period-p stroboscopic sequence with i.i.d. noise on well-separated cycle points."""
    rng = np.random.default_rng(seed)
    centre = np.array([2.0] + [0.0] * (dim - 1))
    cycle = rng.uniform(-1.0, 1.0, (p, dim)) + centre
    # Keep the cycle points at least 0.2 apart so that noise 1e-3 is unambiguous.
    while p > 1 and pdist(cycle).min() < 0.2:
        cycle = rng.uniform(-1.0, 1.0, (p, dim)) + centre
    return cycle[np.arange(n) % p] + noise * rng.standard_normal((n, dim))


def drifting_period_one(n: int = 2000, spread: float = 2.7e-3) -> np.ndarray:
    """A period-1 orbit whose points random-walk over ``spread`` (integration-error drift)."""
    rng = np.random.default_rng(1)
    walk = np.cumsum(rng.standard_normal((n, 8)), axis=0)
    walk *= spread / np.max(np.ptp(walk, axis=0))
    return np.array([0.5, 0.1, 0.3, -0.3, 0.0, 0.0, 0.0, 0.0]) + walk


def rotation(n: int = 500, rho: float = GOLDEN) -> np.ndarray:
    angles = 2.0 * np.pi * rho * np.arange(n)
    return np.column_stack([1.0 + 0.3 * np.cos(angles), 0.3 * np.sin(angles)])


@pytest.mark.parametrize("p", [1, 2, 4, 7])
@pytest.mark.parametrize("tol", [1e-2, None], ids=["tol", "robust"])
def test_noisy_periodic_sequences(p: int, tol: float | None) -> None:
    assert detect_period(periodic(p), tol=tol) == p


def test_one_dimensional_period_doubled() -> None:
    # A period-4 orbit near a period-doubling: two pairs of nearby points, 0.02-0.03 apart
    # (above the robust threshold), so period 2 does not recur and 4 does.
    cycle = np.array([1.0, 0.5, 1.03, 0.52])
    x = cycle[np.arange(300) % 4] + 1e-4 * np.random.default_rng(2).standard_normal(300)
    assert detect_period(x) == 4
    assert detect_period(x, tol=1e-3) == 4
    assert detect_period(x, tol=0.1) == 2


def test_a_split_far_below_the_threshold_is_one_point() -> None:
    # Fig. 9's period-1 orbit at omega = 8.02: the returns alternate by 2e-5 with a tiny
    # period-3 wobble. A finest-clustering search read 2 or 3 here; the smallest period whose
    # recurrence distance is under the threshold is 1.
    n = np.arange(600)
    x = np.array([0.48, 0.1, 0.5, -0.5]) + 2e-5 * np.column_stack(
        [n % 2, (n % 3) / 3.0, np.zeros(600), np.zeros(600)])
    assert detect_period(x) == 1
    assert recurrence_distance(x, 1) < 1e-4 < recurrence_threshold(x)


def test_threshold_follows_the_integration_tolerance() -> None:
    x = drifting_period_one(spread=0.05)  # a wide error walk: too wide for the size criterion
    assert detect_period(x) == 0
    # ... but within what a loose integration (rtol = atol = 1e-4) can walk
    assert recurrence_threshold(x, rtol=1e-4, atol=1e-4) == pytest.approx(
        1e3 * (1e-4 + 1e-4 * np.max(np.abs(x))))
    assert detect_period(x, rtol=1e-4, atol=1e-4) == 1
    assert detect_period(x, rtol=1e-9, atol=1e-9) == 0


def test_drifting_period_one_needs_a_scaled_tolerance() -> None:
    x = drifting_period_one()
    assert detect_period(x) == 1
    assert detect_period(x, tol=1e-2) == 1
    # An atol-sized tolerance is too strict for a weakly contracting orbit (docs/physics.md).
    assert detect_period(x, tol=1.5e-6) == 0


@pytest.mark.parametrize("tol", [1e-2, None], ids=["tol", "robust"])
def test_quasi_periodic_rotation_is_not_periodic(tol: float | None) -> None:
    assert detect_period(rotation(), tol=tol) == 0
    assert detect_period(rotation()[:, 0], tol=tol) == 0


def test_chaotic_cloud_is_not_periodic() -> None:
    x = np.random.default_rng(4).uniform(0.0, 1.0, (1000, 2))
    assert detect_period(x) == 0
    assert detect_period(x, tol=1e-2) == 0


def test_random_switching_between_clusters_is_not_periodic() -> None:
    rng = np.random.default_rng(6)
    x = np.array([[1.0, 0.0], [0.0, 1.0]])[rng.integers(0, 2, 300)]
    x += 1e-4 * rng.standard_normal(x.shape)
    assert detect_period(x) == 0
    assert detect_period(x, tol=1e-2) == 0


@pytest.mark.parametrize("tol", [1e-2, None], ids=["tol", "robust"])
def test_two_band_chaos_is_not_periodic(tol: float | None) -> None:
    # Bands visited alternately (a fixed order) but filled chaotically by the logistic map:
    # the separation gap and the repeating labels alone would call this period 2.
    u = np.empty(600)
    u[0] = 0.3
    for i in range(u.size - 1):
        u[i + 1] = 4.0 * u[i] * (1.0 - u[i])
    x = np.where(np.arange(u.size) % 2 == 0, 1.0, 2.0) + 0.1 * u
    assert detect_period(x, tol=tol) == 0


def test_period_beyond_max_or_too_few_samples() -> None:
    assert detect_period(periodic(5), max_period=4) == 0
    assert detect_period(periodic(5), max_period=4, tol=1e-2) == 0
    # Two samples cannot show that a period-2 cycle repeats.
    assert detect_period(periodic(2, n=3), tol=1e-2) == 0


def test_rational_rotation_is_periodic() -> None:
    assert detect_period(rotation(rho=3.0 / 8.0), tol=1e-9) == 8
    assert detect_period(rotation(rho=3.0 / 8.0)) == 8


def test_detect_period_rejects_bad_input() -> None:
    with pytest.raises(ValueError):
        detect_period(np.zeros((3, 2, 2)))
    with pytest.raises(ValueError):
        detect_period([0.0, np.nan, 0.0])
    with pytest.raises(ValueError):
        detect_period([0.0, 0.0], max_period=0)


# --- set distance ----------------------------------------------------------------------------


def test_set_distance_identical_is_zero() -> None:
    for pts in (periodic(4), np.random.default_rng(5).normal(size=(500, 3))):
        d = set_distance(pts, pts.copy())
        assert d.mean == 0.0 and d.hausdorff == 0.0


@pytest.mark.parametrize("shift", [1e-3, 0.02])
def test_set_distance_of_shifted_clusters_is_the_shift(shift: float) -> None:
    a = periodic(4, noise=0.0)[:4]
    offset = shift * np.array([0.6, 0.8])
    d = set_distance(a, a + offset)
    assert d.mean == pytest.approx(shift, rel=1e-9)
    assert d.hausdorff == pytest.approx(shift, rel=1e-9)


def test_set_distance_mean_tolerates_an_outlier_hausdorff_does_not() -> None:
    a = rotation(400)
    b = np.vstack([rotation(400, rho=GOLDEN + 1e-3), [[3.0, 0.0]]])
    d = set_distance(a, b)
    assert d.mean < 0.02
    assert d.hausdorff == pytest.approx(1.7, abs=0.01)
    assert set_distance(b, a) == d


def test_set_distance_separates_cloud_from_cycle() -> None:
    cloud = rotation(1000)
    assert set_distance(cloud, rotation(1000, rho=0.123456789)).mean < 0.01
    assert set_distance(cloud, periodic(2, noise=0.0)).mean > 0.1


# --- Poincare helpers ------------------------------------------------------------------------


def test_hyperplane_section_of_an_oscillator_is_period_one() -> None:
    # Harmonic oscillator x'' = -x embedded in the 8-D state layout: crossing phi1 = 0 upwards
    # hits the same (l1, l1_dot) point every cycle.
    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        dy = np.zeros(8)
        dy[2], dy[6] = y[6], -y[2]
        dy[0], dy[4] = y[4], -4.0 * y[0]  # l1 at twice the frequency: a second coordinate
        return dy

    section = Hyperplane.coordinate("phi1", 0.0, direction=+1)
    assert section.terminal is False and section.direction == 1
    y0 = np.zeros(8)
    y0[0], y0[2] = 0.2, 0.5
    sol = solve_ivp(rhs, (0.0, 20 * 2 * np.pi), y0, events=[section], rtol=1e-10, atol=1e-10)
    t, pts = poincare_points_from_events(
        sol.t_events, sol.y_events, coordinates=("l1", "l1_dot"), t_min=2 * np.pi
    )
    assert pts.shape == (t.size, 2) and 17 <= t.size <= 20
    assert np.all(t >= 2 * np.pi)
    np.testing.assert_allclose(np.diff(t), 2 * np.pi, rtol=1e-7)
    assert detect_period(pts, tol=1e-6) == 1
    # Each crossing is upward through phi1 = 0.
    full = poincare_points_from_events(sol.t_events, sol.y_events)[1]
    np.testing.assert_allclose(full[:, 2], 0.0, atol=1e-9)
    assert np.all(full[:, 6] > 0.0)


def test_hyperplane_value_and_validation() -> None:
    plane = Hyperplane(np.array([1.0, -2.0]), offset=0.5, direction=-1)
    assert plane(0.0, [3.0, 1.0]) == pytest.approx(0.5)
    with pytest.raises(ValueError):
        Hyperplane(np.zeros(8))
    with pytest.raises(ValueError):
        Hyperplane.coordinate("theta")
    with pytest.raises(ValueError):
        poincare_points_from_events(np.arange(3.0), np.zeros((2, 8)))


def test_plots_draw_on_agg_axes() -> None:
    # A bare Figure on the Agg canvas: no pyplot state, no display needed.
    fig = Figure()
    canvas = FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    angles = np.linspace(0.0, 2 * np.pi, 100)
    line = phase_plane_plot(ax1, np.cos(angles), np.sin(angles))
    assert line.get_xydata().shape == (100, 2)
    artist = poincare_plot(ax2, rotation(50), xlabel="x", ylabel="v", color="r")
    assert artist.get_offsets().shape == (50, 2) and ax2.get_xlabel() == "x"
    with pytest.raises(ValueError):
        poincare_plot(ax2, np.zeros((5, 3)))
    canvas.draw()
