"""The reference backend: compiled integrator against scipy, determinism, statuses, slack."""

from __future__ import annotations

import numpy as np
import pytest

import pendulab
from pendulab.integrator.rig import integrate_rig


def _max_scaled_error(a, b, rtol, atol, names=("l1", "l2", "phi1", "phi2")):
    worst = 0.0
    for n in names:
        x, y = a[n].values, b[n].values
        worst = max(worst, float(np.max(np.abs(x - y) / (atol + rtol * np.abs(y)))))
    return worst


@pytest.fixture(scope="module")
def tight_references():
    """scipy DOP853 at rtol = atol = 1e-13: the yardstick for global errors."""
    out = {}
    for name, t_end in (("fig08_friction", 6.0), ("fig09_bifurcation", 10.0)):
        out[name] = pendulab.simulate(pendulab.load_scenario(name, overrides={
            "simulation.t_end": t_end, "simulation.integrator": "scipy_dop853",
            "simulation.rtol": 1e-13, "simulation.atol": 1e-13}))
    return out


# where a run's steps fall around the friction law's switches (tanh width 1e-4 m/s) decides
# its global error: between tolerances 0.1 % apart it varies 5-50x (for either method and
# either code), so one run is one draw, and each side is the geometric mean of a few
DRAWS = 1.0 + 1e-3 * np.arange(5)


def _mean_error(name, ov, method, ref, tol):
    errors, n_rhs = [], []
    for f in DRAWS:
        run = pendulab.simulate(pendulab.load_scenario(name, overrides={
            **ov, "simulation.rtol": tol * f, "simulation.atol": tol * f,
            "simulation.integrator": method}))
        assert run.attrs["status"] == "completed"
        errors.append(_max_scaled_error(run, ref, tol, tol))
        n_rhs.append(run.attrs["n_rhs"])
    return float(np.exp(np.mean(np.log(errors)))), float(np.mean(n_rhs))


@pytest.mark.parametrize("name", ["fig08_friction", "fig09_bifurcation"])
@pytest.mark.parametrize("tol", [1e-6, 1e-8])
@pytest.mark.parametrize("method, scipy_method", [("dopri5", "scipy"), ("dop853", "scipy_dop853")])
def test_compiled_agrees_with_scipy(tight_references, name, tol, method, scipy_method):
    """Same equations, same Runge-Kutta method: the compiled kernel's global error against a
    tight reference is that of solve_ivp (within noise: the geometric mean over ``DRAWS``),
    and both stay within a bounded multiple of the tolerance (the friction law amplifies local
    errors by ~1e3 over the run)."""
    ref = tight_references[name]
    ov = {"simulation.t_end": float(ref["time"].values[-1])}
    err_a, n_a = _mean_error(name, ov, method, ref, tol)
    err_b, n_b = _mean_error(name, ov, scipy_method, ref, tol)
    assert err_a < 2e4 and err_b < 2e4
    assert err_a <= 3.0 * err_b + 200.0
    # DOP853 skips its 3 dense-output stages in steps without an interior output point
    assert n_a == pytest.approx(n_b, rel=0.15)


def test_compiled_is_deterministic():
    sc = pendulab.load_scenario("fig08_friction", overrides={"simulation.t_end": 5.0})
    a = pendulab.simulate(sc)
    b = pendulab.simulate(sc)
    for v in ("l1", "l2", "phi1", "phi2", "tension", "energy"):
        np.testing.assert_array_equal(a[v].values, b[v].values)


def test_l1_lower_bound_ends_the_run_with_status():
    # a heavy counterweight pulls a non-swinging m1 straight up to its pulley
    sc = pendulab.load_scenario("conservative", overrides={
        "rig.M": 5.0, "initial.phi1": 0.0, "initial.phi2": 0.0, "simulation.t_end": 20.0,
        "simulation.rtol": 1e-8,
        "simulation.atol": 1e-8})
    ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == "l1_lower_bound"
    assert ds["time"].values[-1] < 20.0
    assert float(ds["l1"].min()) > 0
    for method in ("scipy",):
        d2 = pendulab.simulate(sc.replace(**{"simulation.integrator": method}))
        assert d2.attrs["status"] == "l1_lower_bound"
        assert abs(d2.attrs["t_final"] - ds.attrs["t_final"]) < 1e-6


def test_l1_upper_bound_status():
    sc = pendulab.load_scenario("conservative", overrides={
        "rig.M": 0.3, "rig.Ln": 2.5, "simulation.t_end": 20.0})
    ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == "l1_upper_bound"


def test_nan_state_gives_diverged_not_an_exception():
    sc = pendulab.load_scenario("conservative:quick")
    y0 = np.array(sc.initial_state())
    y0[6] = np.nan
    raw = integrate_rig(sc, np.linspace(0, 1, 11), y0)
    assert raw.status == "diverged"
    from pendulab.backend import initial_vector
    from pendulab.scenario import ScenarioError

    with pytest.raises(ScenarioError):
        initial_vector(sc, y0)


def test_violent_spin_flings_m1_to_the_upper_bound():
    # near the pulley with a huge swing rate: the centrifugal pull sends l1 to its upper bound
    sc = pendulab.load_scenario("sam_limit", overrides={"simulation.t_end": 5.0})
    y0 = np.array([1e-3, 0, 0.3, 0, -50.0, 0, 1e6, 0])
    raw = integrate_rig(sc, np.linspace(0, 5, 11), y0)
    assert raw.status == "l1_upper_bound"
    assert raw.t_final < 0.5


def test_diverging_rhs_in_the_kernel_gives_diverged():
    """A state that turns non-finite mid-run ends with "diverged", never an exception."""
    from pendulab.integrator import dopri
    from pendulab.models import kernel as K
    from pendulab.models.parameters import pack

    sc = pendulab.load_scenario("conservative:quick")
    pk = pack(sc)
    y = np.zeros(pk.n_state)
    y[:8] = sc.initial_state()
    p = pk.p.copy()
    p[0] = np.inf  # an infinite counterweight mass: the first stage is non-finite
    out = dopri.solve(K.rhs, 0.0, y, np.linspace(0, 1, 5), p, events=K.events, jump=K.jump,
                      n_events=K.N_EVENTS, directions=K.DIRECTIONS, rtol=1e-8, atol=1e-8,
                      max_steps=10_000, event_capacity=10)
    assert out.status == dopri.DIVERGED


def test_bilateral_slack_is_detected_and_reported():
    sc = pendulab.load_scenario("slack_cable", overrides={"rig.cable": "bilateral"})
    ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == "completed"
    assert float(ds["tension"].min()) < -1.0
    assert bool(ds["slack"].any())
    assert ds.attrs["cable_events"] >= 1


def test_unilateral_cable_goes_slack_and_retensions():
    sc = pendulab.load_scenario("slack_cable")
    ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == "completed"
    assert ds.attrs["cable_events"] >= 2  # slack, then re-tension
    assert float(ds["tension"].min()) >= 0.0
    slack = ds["slack"].values
    assert slack.any() and not slack[-1]
    # while slack, the cable path is shorter than Ln; while taut, exactly Ln
    r = sc.rig
    path = ds["yM"].values + r.s + ds["X0"].values + ds["l1"].values
    assert np.all(path[slack] <= r.Ln + 1e-9)
    np.testing.assert_allclose(path[~slack], r.Ln, atol=1e-9)
    # scipy on the same hybrid model (its own event loop) agrees
    ds2 = pendulab.simulate(sc.replace(**{"simulation.integrator": "scipy_dop853"}))
    assert float(np.max(np.abs(ds["yM"].values - ds2["yM"].values))) < 1e-6
    assert float(np.max(np.abs(ds["l1"].values - ds2["l1"].values))) < 1e-6


def test_unilateral_equals_bilateral_while_taut():
    sc = pendulab.load_scenario("fig09_bifurcation", overrides={
        "simulation.t_end": 5.0, "simulation.rtol": 1e-10, "simulation.atol": 1e-10})
    a = pendulab.simulate(sc)
    b = pendulab.simulate(sc.replace(**{"rig.cable": "unilateral"}))
    assert not bool(a["slack"].any()) and b.attrs["cable_events"] == 0
    # same equations; the two extra (idle) states only change the step-size control's norm
    np.testing.assert_allclose(a["l1"].values, b["l1"].values, atol=1e-6)
