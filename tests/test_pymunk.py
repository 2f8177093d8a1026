"""The pymunk backend: accuracy against the reference, options, unsupported scenarios, statuses.

CI runs the acceptance checks of the issue over 1 s (``engine_agreement:quick``) with the
thresholds the issue sets for 5 s (stricter per second: the first-order error grows in time);
the 5 s checks themselves are marked ``slow``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import pendulab
from pendulab.backend import UnsupportedScenario
from pendulab.scenario import ScenarioError

pytest.importorskip("pymunk")

from pendulab.backends.pymunk import ACCURATE_OPTIONS, PymunkBackend  # noqa: E402
from pendulab.backends.pymunk.backend import RawRun, _combine  # noqa: E402
from pendulab.backends.pymunk.scene import build_scene  # noqa: E402

BACKEND = PymunkBackend()
QUICK = "engine_agreement:quick"
ONE_SECOND = {"simulation.t_end": 1.0}


def position_error(traj, ref) -> float:
    """Largest world-position error (m) of M, m1, m2 over the common samples."""
    n = min(traj.time.size, ref.time.size)
    assert np.allclose(traj.time.values[:n], ref.time.values[:n], atol=1e-12)
    worst = 0.0
    for bx, by in (("xM", "yM"), ("x1", "y1"), ("x2", "y2")):
        e = np.hypot(traj[bx].values[:n] - ref[bx].values[:n],
                     traj[by].values[:n] - ref[by].values[:n])
        worst = max(worst, float(np.max(e)))
    return worst


def load(name: str, **overrides):
    return pendulab.load_scenario(name, overrides=overrides)


_REFS: dict = {}


def reference(sc):
    if sc.hash not in _REFS:
        _REFS[sc.hash] = pendulab.simulate(sc, backend="reference")
    return _REFS[sc.hash]


def pymunk_error(name: str, **overrides) -> tuple[float, object]:
    sc = load(name, **overrides)
    ref = reference(load(name, **{k: v for k, v in overrides.items()
                                  if not k.startswith("backends.")}))
    traj = BACKEND.simulate(sc)
    assert traj.attrs["status"] == ref.attrs["status"] == "completed"
    assert traj.time.size == ref.time.size
    return position_error(traj, ref), traj


# --- accuracy (the acceptance, CI horizon 1 s) ------------------------------------

def test_frictionless_first_order_accuracy():
    err, traj = pymunk_error(QUICK, **{"backends.pymunk.timestep": 1e-5})
    assert err < 3e-5  # measured 8.4e-6 m
    assert traj.attrs["richardson"] == 0


def test_richardson_accuracy():
    err, traj = pymunk_error(QUICK, **{"backends.pymunk.timestep": 1e-5,
                                       "backends.pymunk.richardson": True})
    assert err < 5e-6  # measured 1.2e-7 m (the penalty cable's stretch floor)
    assert traj.attrs["richardson"] == 1


def test_friction_solenoid_accuracy():
    err, traj = pymunk_error("engine_agreement:friction_solenoid", **ONE_SECOND,
                             **{"backends.pymunk.timestep": 1e-5})
    assert err < 5e-5  # measured 8.3e-6 m
    # the friction and the solenoid really act (and are logged)
    assert np.max(np.abs(traj.friction.values)) > 1e-3
    assert np.max(np.abs(traj.F_em.values)) > 1e-2


def test_observed_order_near_one():
    from pendulab.backends.pymunk.convergence import timestep_study

    study = timestep_study(QUICK, (8e-5, 4e-5, 2e-5))
    assert [r[3] for r in study.rows] == ["completed"] * 3
    assert 0.9 < study.order < 1.1  # measured 1.000
    assert study.table[0][1] > 3.5 * study.table[-1][1]


def test_richardson_is_second_order_above_floor():
    from pendulab.backends.pymunk.convergence import timestep_study

    plain = timestep_study(QUICK, (8e-5,))
    rich = timestep_study(QUICK, (8e-5,), richardson=True)
    # one Richardson run at 8e-5 beats the plain run by far more than the factor 2 of
    # halving the step: the O(h) term cancels
    assert rich.table[0][1] < plain.table[0][1] / 50


@pytest.mark.slow
@pytest.mark.parametrize("variant, options, limit", [
    ("engine_agreement", {"backends.pymunk.timestep": 1e-5}, 3e-5),
    ("engine_agreement", {"backends.pymunk.timestep": 1e-5,
                          "backends.pymunk.richardson": True}, 5e-6),
    ("engine_agreement:friction_solenoid", {"backends.pymunk.timestep": 1e-5}, 5e-5),
])
def test_acceptance_5s(variant, options, limit):
    err, _ = pymunk_error(variant, **options)
    assert err < limit


@pytest.mark.slow
def test_accurate_options_5s():
    ov = {f"backends.pymunk.{k}": v for k, v in ACCURATE_OPTIONS.items()}
    for variant in ("engine_agreement", "engine_agreement:friction_solenoid"):
        err, _ = pymunk_error(variant, **ov)
        assert err < 5e-6


# --- the model it builds -------------------------------------------------------------------

def test_scene_uses_model_frame_and_shared_excitation():
    sc = load("engine_agreement:crank")
    y0 = sc.initial_state()
    scene = build_scene(sc, np.asarray(y0, float), 0.3, cable_stiffness=1e8,
                        cable_damping=0.0)
    assert tuple(scene.space.gravity) == (0.0, sc.rig.g)  # Y down, no conversion
    assert scene.slider.body_type == scene.slider.KINEMATIC
    assert scene.M.position.x == -sc.rig.s
    for t in (0.0, 0.37, 1.9):
        X0, X0d, _ = scene.act.excitation(t)
        assert scene.excitation(t) == pytest.approx((X0, X0d), abs=1e-15)
    sine = build_scene(load(QUICK), np.asarray(y0, float), 0.0, cable_stiffness=1e8,
                       cable_damping=0.0)
    assert sine.sine is not None
    for t in (0.0, 0.37, 1.9):
        assert sine.excitation(t) == pytest.approx(sine.act.excitation(t)[:2], abs=1e-15)


def test_slider_follows_excitation_and_m_stays_on_its_line():
    sc = load(QUICK, **{"simulation.t_end": 0.2})
    traj = BACKEND.simulate(sc)
    t = traj.time.values
    X0 = sc.excitation.f0 * np.sin(sc.excitation.omega * t + sc.excitation.theta)
    np.testing.assert_allclose(traj.X0.values, X0, atol=1e-12)
    np.testing.assert_array_equal(traj.xM.values, -sc.rig.s)
    # the taut cable keeps its length to the penalty stretch (about M g / kc)
    assert np.max(np.abs(traj.cable_stretch.values)) < 1e-6


def test_richardson_combination():
    t = np.array([0.0, 1.0])
    z1 = np.ones((2, 16))
    z2 = np.full((2, 16), 3.0)
    z1[:, 12], z2[:, 12] = 10.0, 11.0
    out = _combine(RawRun(t, z1, np.array([False, True]), "completed", 10, 1.0),
                   RawRun(t, z2, np.array([False, False]), "completed", 20, 2.0))
    np.testing.assert_allclose(out.z[:, 0], 5.0)  # 2 * 3 - 1
    np.testing.assert_allclose(out.z[:, 12], 12.0)
    assert out.slack.tolist() == [False, True]
    assert out.n_steps == 30


@pytest.mark.parametrize("overrides", [
    {"rig.connection": "cable"},
    {"rig.connection": "none"},
    {"excitation.kind": "crank", "excitation.crank.mode": "servo_sine"},
    {"friction.model": "coulomb_viscous", "friction.mu": [0.001, 0.001],
     "friction.normal_tension": "dynamic"},
])
def test_variants_agree(overrides):
    ov = {**overrides, "simulation.t_end": 0.5}
    err, traj = pymunk_error(QUICK, **ov)
    assert err < 3e-5
    if overrides.get("rig.connection") == "none":
        np.testing.assert_array_equal(traj.l2.values, 0.0)
        np.testing.assert_array_equal(traj.phi2.values, 0.0)


def test_generalized_state_and_energy_match_reference():
    sc = load(QUICK, **{"simulation.t_end": 0.5})
    ref = reference(sc)
    traj = BACKEND.simulate(sc)
    for q, tol in (("l1", 3e-5), ("l2", 3e-5), ("phi1", 1e-4), ("phi2", 1e-4),
                   ("l1_dot", 1e-3), ("l2_dot", 1e-3), ("phi1_dot", 1e-3),
                   ("phi2_dot", 1e-3)):
        assert np.max(np.abs(traj[q].values - ref[q].values)) < tol, q
    assert np.max(np.abs(traj.energy.values - ref.energy.values)) < 1e-3
    assert np.max(np.abs(traj.tension.values - ref.tension.values)) < 0.2
    for k in ("l1", "tension", "energy", "X0"):
        assert traj[k].attrs["units"] == ref[k].attrs["units"]


# --- statuses ---------------------------------------------------------------------------

def test_diverging_run_reports_diverged():
    # h = 1.6e-4 s is past the stability limit of the kc = 1e8 N/m penalty cable
    sc = load(QUICK, **{"backends.pymunk.timestep": 1.6e-4})
    traj = BACKEND.simulate(sc)
    assert traj.attrs["status"] == "diverged"
    assert traj.time.size < 101
    assert np.all(np.isfinite(traj.yM.values))


def test_upper_bound_status():
    sc = load(QUICK, **{"rig.M": 0.3, "rig.Ln": 2.0})
    ref = reference(sc)
    traj = BACKEND.simulate(sc)
    assert ref.attrs["status"] == "l1_upper_bound"
    assert traj.attrs["status"] == "l1_upper_bound"
    assert abs(traj.time.values[-1] - ref.time.values[-1]) < 0.011


def test_lower_bound_status():
    # m1 hangs straight under O2 and the heavy M drags it through the pulley
    sc = load(QUICK, **{"rig.M": 5.0, "initial.phi1": 0.0, "initial.phi2": 0.0,
                        "excitation.f0": 0.0})
    ref = reference(sc)
    traj = BACKEND.simulate(sc)
    assert ref.attrs["status"] == "l1_lower_bound"
    assert traj.attrs["status"] == "l1_lower_bound"
    assert abs(traj.time.values[-1] - ref.time.values[-1]) < 0.011


def test_slack_cable_marked():
    # start shortly before the slack phase of slack_cable (t about 9.97 s) from the
    # reference's own state there
    sc = load("slack_cable")
    ref_sc = load("slack_cable", **{"simulation.t_end": 10.0})
    ref = reference(ref_sc)
    i0 = int(np.searchsorted(ref.time.values, 9.9))
    names = ("l1", "l2", "phi1", "phi2", "l1_dot", "l2_dot", "phi1_dot", "phi2_dot")
    y0 = [float(ref[v].values[i0]) for v in names]
    traj = BACKEND.simulate(sc, t_eval=ref.time.values[i0:], initial_state=y0)
    assert traj.attrs["status"] == "completed"
    ref_slack = ref.slack.values[i0:]
    assert ref_slack.any() and traj.slack.values.any()
    assert not traj.slack.values[:10].any()
    assert np.all(traj.tension.values[traj.slack.values & ~ref_slack] < 1.0)
    assert traj.attrs["engine_cable"].startswith("tension-only")
    sub = ref.isel(time=slice(i0, None))
    assert position_error(traj, sub) < 1e-4


def test_t_eval_off_the_step_grid():
    sc = load(QUICK)
    t = np.array([0.0, 0.0123456, 0.05, 0.0777])
    traj = BACKEND.simulate(sc, t_eval=t)
    np.testing.assert_array_equal(traj.time.values, t)
    ref = pendulab.simulate(sc, backend="reference", t_eval=t)
    assert position_error(traj, ref) < 1e-5


# --- options and unsupported scenarios ------------------------------------------------------

def test_unknown_option_names_key():
    sc = load(QUICK, **{"backends.pymunk.substeps": 3})
    with pytest.raises(ScenarioError, match="backends.pymunk.substeps"):
        BACKEND.simulate(sc)


@pytest.mark.parametrize("key, value", [
    ("timestep", -1e-5), ("timestep", "fast"), ("cable_stiffness", 0.0),
    ("cable_damping", -1.0), ("richardson", 1), ("iterations", 0),
])
def test_bad_option_values(key, value):
    sc = load(QUICK, **{f"backends.pymunk.{key}": value})
    with pytest.raises(ScenarioError, match=f"backends.pymunk.{key}"):
        BACKEND.simulate(sc)


@pytest.mark.parametrize("model", ["stick_slip", "lugre"])
def test_unsupported_friction_model(model):
    sc = load("engine_agreement:friction_solenoid", **{"friction.model": model})
    with pytest.raises(UnsupportedScenario, match=f"'friction.model' = '{model}'.*pymunk"):
        BACKEND.simulate(sc)


def test_registered_and_capabilities():
    from pendulab.registry import get_backend

    assert isinstance(get_backend("pymunk"), PymunkBackend)
    assert {"sine", "crank_slider_sine", "solenoid", "coulomb_viscous",
            "unilateral_cable", "connection_cable"} <= BACKEND.capabilities
    assert "lugre" not in BACKEND.capabilities
    assert math.isclose(ACCURATE_OPTIONS["timestep"], 4e-5)


def test_render_pymunk_writes_video(tmp_path):
    import imageio.v2 as imageio

    from pendulab.backends.pymunk.render import RenderError, render_pymunk

    out = render_pymunk(load(QUICK), tmp_path / "rig.mp4", fps=20, size=(96, 64), seconds=0.2)
    assert out["frames"] == 4 and out["status"] == "completed"
    frames = [f for f in imageio.get_reader(str(out["video"]))]
    assert len(frames) == 4 and frames[0].shape == (64, 96, 3)
    # something is drawn: not a blank frame
    assert frames[0].min() < 128
    with pytest.raises(RenderError, match="size"):
        render_pymunk(load(QUICK), tmp_path / "bad.mp4", size=(95, 64), seconds=0.2)
    assert not (tmp_path / "bad.mp4").exists()
