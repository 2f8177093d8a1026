"""MuJoCo backend: agreement with the reference (the issue's acceptance), options, errors."""

from __future__ import annotations

import numpy as np
import pytest

import pendulab
from pendulab.backend import UnsupportedScenario
from pendulab.scenario import ScenarioError

mujoco = pytest.importorskip("mujoco")

from pendulab.backends.mujoco import ACCURATE_OPTIONS, MujocoBackend  # noqa: E402
from pendulab.backends.mujoco.convergence import position_error  # noqa: E402
from pendulab.backends.mujoco.rig import export_mjcf  # noqa: E402

# DOP853 at the scenario's rtol = atol = 1e-12: the same truth as dopri5, 20x faster
REF = {"simulation.integrator": "dop853"}


def _reference(sc):
    return pendulab.simulate(sc.replace(**REF), backend="reference")


def _mujoco(sc, **opts):
    opts = {**ACCURATE_OPTIONS, **opts}
    return MujocoBackend().simulate(sc.replace(**{f"backends.mujoco.{k}": v
                                                  for k, v in opts.items()}))


@pytest.mark.parametrize("name, tol", [
    ("engine_agreement", 1e-5),
    ("engine_agreement:friction_solenoid", 2e-5),
])
def test_agreement_with_reference(name, tol):
    sc = pendulab.load_scenario(name)
    ref, mj = _reference(sc), _mujoco(sc)
    assert mj.attrs["status"] == "completed"
    assert mj.time.size == ref.time.size
    err = position_error(mj, ref)
    assert err < tol, f"{name}: largest position error {err:.3g} m"
    # the cable stays taut (M never meets its pulley) and its tension matches after t0
    assert not mj.slack.values.any()
    assert np.max(np.abs(mj.tension.values[1:] - ref.tension.values[1:])) < 1e-3
    if sc.friction.model != "none":
        assert np.max(np.abs(mj.friction.values - ref.friction.values)) < 1e-5
        assert np.max(np.abs(mj.F_em.values - ref.F_em.values)) < 1e-3
        assert np.max(np.abs(mj.friction.values)) > 0
    # generalized coordinates mapped back through models.geometry agree as well
    for v in ("l1", "l2", "phi1", "phi2"):
        assert np.max(np.abs(mj[v].values - ref[v].values)) < 2e-5


def test_crank_slider_follows_commanded_X0():
    sc = pendulab.load_scenario("engine_agreement:crank")
    ref, mj = _reference(sc), _mujoco(sc)
    assert mj.attrs["status"] == "completed"
    X0_cmd = np.array([sc_x for sc_x in ref.X0.values])
    assert np.max(np.abs(mj.X0.values - X0_cmd)) < 1e-5
    assert position_error(mj, ref) < 2e-5


def test_slack_phase_agrees_with_unilateral_reference():
    sc = pendulab.load_scenario("slack_cable", {"simulation.t_end": 10.5})
    ref = pendulab.simulate(sc, backend="reference")
    mj = _mujoco(sc)
    rs, ms = ref.slack.values, mj.slack.values
    assert rs.any() and ms.any()
    slack = np.flatnonzero(rs)
    i0, i1 = slack[0], slack[-1]
    # the engine cable goes slack within a sample of the reference and re-tensions with it
    assert abs(np.flatnonzero(ms)[0] - i0) <= 1
    assert abs(np.flatnonzero(ms)[-1] - i1) <= 2
    e = np.maximum.reduce([
        np.hypot(mj[x].values - ref[x].values, mj[y].values - ref[y].values)
        for x, y in (("xM", "yM"), ("x1", "y1"), ("x2", "y2"))])
    assert e[i0:i1 + 1].max() < 1e-4
    assert e.max() < 2e-4
    assert np.all(mj.tension.values[ms] == 0)


@pytest.mark.parametrize("connection", ["none", "cable"])
def test_other_connections_run(connection):
    sc = pendulab.load_scenario("engine_agreement:quick", {"rig.connection": connection,
                                                           "simulation.t_end": 0.3})
    ref, mj = _reference(sc), _mujoco(sc)
    assert mj.attrs["status"] == "completed"
    # the rope link stretches under m2's weight; the reference's link is rigid
    assert position_error(mj, ref) < (1e-5 if connection == "none" else 1e-4)
    if connection == "none":
        assert np.all(mj.l2.values == 0) and np.all(mj.phi2.values == 0)
    else:
        # l2 is the engine rope's own extension (m), as on every engine: at most its stretch
        assert np.max(np.abs(mj.l2.values)) < 1e-4


def test_unknown_and_bad_options():
    sc = pendulab.load_scenario("engine_agreement:quick")
    with pytest.raises(ScenarioError, match="backends.mujoco.timstep"):
        MujocoBackend().simulate(sc.replace(**{"backends.mujoco.timstep": 1e-4}))
    with pytest.raises(ScenarioError, match="backends.mujoco.integrator"):
        MujocoBackend().simulate(sc.replace(**{"backends.mujoco.integrator": "rk45"}))
    with pytest.raises(ScenarioError, match="backends.mujoco.solref"):
        MujocoBackend().simulate(sc.replace(**{"backends.mujoco.solref": [1e-3]}))
    with pytest.raises(ScenarioError, match="backends.mujoco.timestep"):
        MujocoBackend().simulate(sc.replace(**{"backends.mujoco.timestep": -1.0}))


@pytest.mark.parametrize("model", ["lugre", "stick_slip"])
def test_unsupported_friction_is_refused_before_start(model):
    sc = pendulab.load_scenario("engine_agreement:quick", {"friction.model": model})
    with pytest.raises(UnsupportedScenario, match="friction.model"):
        MujocoBackend().simulate(sc)


def test_diverging_run_reports_diverged():
    # the crank's PD term at 1e6 rad/s is far outside RK4's stability region at dt = 1e-3
    sc = pendulab.load_scenario("engine_agreement:crank", {
        "simulation.t_end": 1.0,
        "backends.mujoco.timestep": 1e-3, "backends.mujoco.tracking_frequency": 1e6})
    mj = MujocoBackend().simulate(sc)
    assert mj.attrs["status"] == "diverged"
    assert mj.time.size < 101
    assert np.all(np.isfinite(mj.l1.values))


def test_frictionless_sine_run_is_mujoco_alone():
    # no callback: the slider is MuJoCo's joint spring started on the sine, and follows it
    from pendulab.backends.mujoco.backend import prepare

    sc = pendulab.load_scenario("engine_agreement:quick")
    assert prepare(sc).callback is None
    assert prepare(sc.replace(**{"coils.enabled": True})).callback is not None
    mj = _mujoco(sc)
    e = sc.excitation
    X0 = e.f0 * np.sin(e.omega * mj.time.values + e.theta)
    assert np.max(np.abs(mj.X0.values - X0)) < 1e-10


def test_control_callback_is_restored():
    def mine(m, d):
        pass

    mujoco.set_mjcb_control(mine)
    try:
        sc = pendulab.load_scenario("engine_agreement:quick", {"simulation.t_end": 0.05})
        MujocoBackend().simulate(sc)
        assert mujoco.get_mjcb_control() is mine
    finally:
        mujoco.set_mjcb_control(None)


def test_export_mjcf_compiles_with_cable_through_four_sites(tmp_path):
    sc = pendulab.load_scenario("engine_agreement:crank")
    path = export_mjcf(sc, tmp_path / "rig.xml")
    m = mujoco.MjModel.from_xml_path(str(path))
    cable = m.tendon("cable")
    adr, num = int(m.tendon_adr[cable.id]), int(m.tendon_num[cable.id])
    sites = [m.site(int(m.wrap_objid[adr + i])).name for i in range(num)]
    assert sites == ["M_site", "O1", "O2", "m1_site"]
    assert m.tendon_range[cable.id][1] == pytest.approx(sc.rig.Ln)
    assert m.eq("rod_slider").id >= 0 and m.nkey == 1
    # the keyframe starts the rig at the scenario's initial state, cable exactly at Ln
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    assert d.ten_length[cable.id] == pytest.approx(sc.rig.Ln, abs=1e-12)
    assert d.xpos[m.body("m1").id][2] == pytest.approx(
        -sc.initial.l1 * np.cos(sc.initial.phi1), abs=1e-12)


def test_export_mjcf_cli(tmp_path):
    from pendulab.cli import main

    out = tmp_path / "rig.xml"
    assert main(["export-mjcf", "engine_agreement", "-o", str(out)]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.neq == 0 and m.tendon("link").id >= 0
