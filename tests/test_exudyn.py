"""The Exudyn backend: agreement with the reference, options, refusals, statuses."""

from __future__ import annotations

import numpy as np
import pytest

import pendulab
from pendulab.backend import UnsupportedScenario
from pendulab.scenario import ScenarioError

pytest.importorskip("exudyn")

from pendulab.backends.exudyn import ACCURATE_OPTIONS, ExudynBackend  # noqa: E402
from pendulab.backends.exudyn.convergence import position_error  # noqa: E402


def _scenario(name: str, **overrides):
    sc = pendulab.load_scenario(name)
    return sc.replace(**overrides) if overrides else sc


def _pair(sc):
    exu = pendulab.simulate(sc, backend="exudyn")
    ref = pendulab.simulate(sc, backend="reference")
    return exu, ref


def test_accurate_options_are_valid_and_defaults():
    be = ExudynBackend()
    sc = _scenario("engine_agreement:quick",
                   **{f"backends.exudyn.{k}": v for k, v in ACCURATE_OPTIONS.items()})
    opts = be.check(sc)
    for k, v in ACCURATE_OPTIONS.items():
        assert opts[k] == v


def test_frictionless_fig9_agreement():
    exu, ref = _pair(_scenario("engine_agreement"))
    assert exu.attrs["status"] == "completed"
    assert exu.time.size == ref.time.size
    assert position_error(exu, ref) < 1e-5
    assert not exu.slack.any()
    # tension at M from the engine's rope force, not a reconstruction
    assert np.max(np.abs(exu.tension.values - ref.tension.values)) < 1e-2


def test_friction_and_solenoid_agreement():
    exu, ref = _pair(_scenario("engine_agreement:friction_solenoid"))
    assert exu.attrs["status"] == "completed"
    assert position_error(exu, ref) < 2e-5
    assert np.max(np.abs(exu.F_em.values)) > 0.1  # the solenoid did act
    assert np.max(np.abs(exu.friction.values - ref.friction.values)) < 1e-3


def test_crank_slider_follows_command():
    from pendulab.models.actuators.shared import ActuatorSet

    sc = _scenario("engine_agreement:crank")
    exu, ref = _pair(sc)
    act = ActuatorSet.from_scenario(sc)
    commanded = np.array([act.excitation(t)[0] for t in exu.time.values])
    assert np.max(np.abs(exu.X0.values - commanded)) < 1e-5
    assert position_error(exu, ref) < 1e-5


def test_servo_sine_crank_short():
    sc = _scenario("engine_agreement:quick", **{"excitation.kind": "crank",
                                                "excitation.crank.mode": "servo_sine"})
    exu, ref = _pair(sc)
    assert position_error(exu, ref) < 1e-5
    assert np.max(np.abs(exu.X0.values - ref.X0.values)) < 1e-8


def test_observed_order_is_two():
    sc = _scenario("engine_agreement:quick")
    runs = [pendulab.simulate(sc.replace(**{"backends.exudyn.timestep": h}), backend="exudyn")
            for h in (4e-4, 2e-4, 1e-4)]
    d1 = position_error(runs[0], runs[1])
    d2 = position_error(runs[1], runs[2])
    assert 1.6 < np.log2(d1 / d2) < 2.5


def test_off_grid_output_times_and_initial_state():
    sc = _scenario("engine_agreement:quick")
    t = np.array([0.0, 0.01234, 0.3, 0.77777])
    y0 = np.array(sc.initial_state())
    y0[2] = 0.4
    exu = pendulab.simulate(sc, backend="exudyn", t_eval=t, initial_state=y0)
    ref = pendulab.simulate(sc, backend="reference", t_eval=t, initial_state=y0)
    np.testing.assert_allclose(exu.time.values, t)
    assert abs(exu.phi1.values[0] - 0.4) < 1e-9
    assert position_error(exu, ref) < 2e-6
    assert np.max(np.abs(exu.phi1_dot.values - ref.phi1_dot.values)) < 1e-4


@pytest.mark.parametrize("connection", ["cable", "none"])
def test_other_connections_run(connection):
    sc = _scenario("engine_agreement:quick", **{"rig.connection": connection})
    exu, ref = _pair(sc)
    assert exu.attrs["status"] == "completed"
    # connection "cable": a stiff tension-only rope (1e5 N/m) against the reference's rod
    assert position_error(exu, ref) < (5e-4 if connection == "cable" else 2e-5)
    if connection == "none":
        assert np.all(exu.l2.values == 0.0) and np.all(exu.phi2.values == 0.0)


def test_slack_phase_marked_and_followed():
    # the unilateral reference goes slack at t = 9.97 s and re-tensions at 10.11 s
    sc = _scenario("slack_cable", **{"simulation.t_end": 10.3})
    exu, ref = _pair(sc)
    assert exu.attrs["status"] == "completed"
    assert ref.slack.any() and exu.slack.any()
    assert np.sum(exu.slack.values != ref.slack.values) <= 2
    assert position_error(exu, ref) < 2e-4
    # while slack the regularized rope pushes with at most the regularization force
    assert exu.tension.values.min() >= -1.001 * exu.attrs["regularization_force"]


def test_unknown_option_is_an_error():
    sc = _scenario("engine_agreement:quick", **{"backends.exudyn.stepsize": 1e-4})
    with pytest.raises(ScenarioError, match="backends.exudyn.stepsize"):
        pendulab.simulate(sc, backend="exudyn")


@pytest.mark.parametrize("key,value", [("timestep", -1e-4), ("cable_stiffness", 0.0),
                                       ("regularization_force", 0.0), ("solver", "newmark"),
                                       ("spectral_radius", 1.5)])
def test_bad_option_values(key, value):
    sc = _scenario("engine_agreement:quick", **{f"backends.exudyn.{key}": value})
    with pytest.raises(ScenarioError, match=f"backends.exudyn.{key}"):
        pendulab.simulate(sc, backend="exudyn")


@pytest.mark.parametrize("solver", ["rk44", "explicit_euler", "dopri5"])
def test_explicit_solver_refused_not_frozen(solver):
    sc = _scenario("engine_agreement:quick", **{"backends.exudyn.solver": solver})
    with pytest.raises(ScenarioError, match="freeze the prescribed slider"):
        pendulab.simulate(sc, backend="exudyn")


def test_trapezoidal_solver_moves_slider():
    sc = _scenario("engine_agreement:quick",
                   **{"backends.exudyn.solver": "trapezoidal_index2"})
    exu, ref = _pair(sc)
    assert np.max(np.abs(exu.X0.values - ref.X0.values)) < 1e-8
    assert position_error(exu, ref) < 1e-4


@pytest.mark.parametrize("model", ["lugre", "stick_slip"])
def test_unsupported_friction_refused(model):
    sc = _scenario("engine_agreement:quick", **{"friction.model": model})
    with pytest.raises(UnsupportedScenario, match="friction.model"):
        pendulab.simulate(sc, backend="exudyn")


def test_diverging_run_gives_status_diverged():
    # without numerical damping (spectral radius 1): at 0.9 the one-constraint model rides
    # out this step and stiffness
    sc = _scenario("engine_agreement:quick", **{"backends.exudyn.timestep": 0.02,
                                                "backends.exudyn.cable_stiffness": 1e12,
                                                "backends.exudyn.spectral_radius": 1.0})
    exu = pendulab.simulate(sc, backend="exudyn")
    assert exu.attrs["status"] == "diverged"
    assert exu.time.size < 101
    assert np.all(np.isfinite(exu.l1.values))


def test_lower_bound_at_the_pulley_radius_as_the_reference():
    # m1 hangs straight under O2 and the heavy M drags it into the pulley: the run stops at
    # l1 = l1_min (0.035 m), where the reference ends, not at l1 = 0
    sc = _scenario("engine_agreement:quick", **{"rig.M": 5.0, "initial.phi1": 0.0,
                                                "initial.phi2": 0.0, "excitation.f0": 0.0})
    exu, ref = _pair(sc)
    assert exu.attrs["status"] == ref.attrs["status"] == "l1_lower_bound"
    assert exu.time.values[-1] == ref.time.values[-1]
    assert float(exu.l1.min()) > sc.rig.l1_min


def test_a_divergence_past_a_bound_is_the_bound():
    from pendulab.backends.exudyn.backend import bound_before_divergence

    ok = np.ones(6, bool)
    inside, finite, lower = ok.copy(), ok.copy(), ~ok
    assert bound_before_divergence(inside, finite, lower) is None
    finite[4:] = False  # Newton failed at step 4 ...
    assert bound_before_divergence(inside, finite, lower) is None  # ... inside the bounds
    inside[3:] = False  # M passed its pulley at step 3, then Newton failed
    assert bound_before_divergence(inside, finite, lower) == "l1_upper_bound"
    lower[3:] = True
    assert bound_before_divergence(inside, finite, lower) == "l1_lower_bound"
    finite[3] = False  # non-finite at the step that left the bounds: a divergence
    assert bound_before_divergence(inside, finite, lower) is None


def test_quiet_fast_and_writable(capfd, tmp_path, monkeypatch):
    from pendulab import progress
    from pendulab.trajectory import read_trajectory, write_trajectory

    # Exudyn itself prints nothing (pendulab's own progress bar is switched off here)
    monkeypatch.setattr(progress, "_ENABLED", [False])
    exu = pendulab.simulate(_scenario("engine_agreement:quick"), backend="exudyn")
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    back = read_trajectory(write_trajectory(exu, tmp_path / "t.nc"))
    np.testing.assert_array_equal(back.x2.values, exu.x2.values)
    assert exu.attrs["wall_time"] < 10.0
    assert exu.attrs["backend"] == "exudyn" and exu.attrs["engine_version"].startswith("exudyn")


def test_a_finished_run_frees_its_system(monkeypatch):
    # the system and its Python user functions form a cycle through C++ that the collector
    # cannot break: before the reset every run's step sensors stayed in memory (an orbit
    # chain of 300-period runs grew a worker by ~0.7 GB per omega until the OOM killer)
    import pendulab.backends.exudyn.backend as xb

    built = []
    run_rig = xb.run_rig

    def spy(*args, **kwargs):
        raw, rig = run_rig(*args, **kwargs)
        built.append(rig)
        return raw, rig

    monkeypatch.setattr(xb, "run_rig", spy)
    sc = pendulab.load_scenario("engine_agreement:quick")
    pendulab.simulate(sc.replace(**{"simulation.t_end": 0.05}), backend="exudyn")
    assert len(built) == 1 and built[0].SC.NumberOfSystems() == 0
