"""The system interface (analysis/system.py): the reference's orbit diagrams and sections
through it equal the numbers recorded before it existed; engines start at t0 > 0 with the
right forcing phase; finite-difference tangents; crossings by spline roots."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pendulab.analysis.orbit_diagram import OrbitContext, orbit_point
from pendulab.analysis.poincare import Hyperplane, section_crossings
from pendulab.analysis.system import EngineSystem, ReferenceSystem, system_for
from pendulab.scenario import ScenarioError, load_scenario

# Recorded by tests/record_reference_orbits.py (first on main at 9ce4905, before
# analysis/system.py; again when the generated equations were simplified, whose last bits
# 300 periods carry into every digit): orbit_point of fig09_bifurcation:quick (300 periods,
# recorded from 200) at three omegas, fresh and continued along the omegas, and the sections
# of fig10_poincare_quasiperiodic:quick (stroboscopic and phi1 = 0 upwards).
RECORDED_FILE = Path(__file__).parent / "data" / "reference_orbits.npz"
RECORDED = np.load(RECORDED_FILE)
EXACT = {"rtol": 1e-12, "atol": 1e-12}


@pytest.fixture(autouse=True)
def _quiet():
    from pendulab import progress

    progress.set_enabled(False)


def orbit_numbers(omegas) -> dict[str, np.ndarray]:
    """The recorded orbit-diagram numbers at ``omegas``, fresh and continued, by key."""
    # The recorded run at omega = 8.0 took m1 to l1 = 4.7 mm, inside the physical bound
    # (rig.pulley_radius + rig.m1_radius = 0.035 m: it now ends there, tests/test_l1_bound.py);
    # the point pulley these numbers were recorded with keeps them a bit-for-bit check.
    point_pulley = {"rig.pulley_radius": 0.0, "rig.m1_radius": 0.0}
    ctx = OrbitContext(scenario=load_scenario("fig09_bifurcation:quick", point_pulley))
    out: dict[str, list] = {}
    previous = None
    for omega in omegas:
        for kind, start in (("fresh", None), ("continued", previous)):
            res = orbit_point({"excitation.omega": float(omega)}, start, ctx)
            out.setdefault(f"{kind}_l1", []).append(res.data["l1"])
            out.setdefault(f"{kind}_state_every10", []).append(res.data["state"][::10])
            out.setdefault(f"{kind}_final_state", []).append(res.final_state)
            out.setdefault(f"{kind}_period", []).append(res.attrs["period"])
            if kind == "continued":
                previous = res.final_state
    return {"omegas": np.asarray(omegas, dtype=float)} | {k: np.array(v) for k, v in out.items()}


def section_numbers() -> tuple[dict[str, np.ndarray], float, float]:
    """The recorded section numbers of fig10 quick by key, the system's time after the phi1
    section and the section's end time (s)."""
    sc = load_scenario("fig10_poincare_quasiperiodic:quick")
    system = system_for(sc)
    T = system.period
    t_rec, t_end = sc.sweep.record_from * T, sc.sweep.periods * T
    sec = system.section(Hyperplane.coordinate("phi1", 0.0, 1), t_end=t_end, t_record=t_rec,
                         dt_output=min(sc.simulation.dt_output, T / 50))
    time_after = system.time
    out = {"phi1_n_points": np.array(sec.t.size), "phi1_t": sec.t[::3],
           "phi1_points": sec.points[::3], "orbit_t_every200": sec.t_orbit[::200],
           "orbit_y_every200": sec.y_orbit[::200]}
    system.reinit()
    strob = system.orbit(sc.sweep.periods, sc.sweep.record_from)
    out |= {"strob_t": strob.t[::3], "strob_points": strob.y[::3]}
    return out, time_after, t_end


def test_reference_orbit_diagram_equals_the_recorded_numbers():
    got = orbit_numbers(RECORDED["omegas"])
    for key, value in got.items():
        if key.endswith("_period"):
            np.testing.assert_array_equal(value, RECORDED[key], err_msg=key)
        else:
            np.testing.assert_allclose(value, RECORDED[key], **EXACT, err_msg=key)


def test_reference_sections_equal_the_recorded_numbers():
    got, time_after, t_end = section_numbers()
    assert got["phi1_n_points"] == RECORDED["phi1_n_points"]
    for key, value in got.items():
        np.testing.assert_allclose(value, RECORDED[key], **EXACT, err_msg=key)
    assert time_after == pytest.approx(t_end)


def test_state_time_reinit_and_set_parameter():
    sc = load_scenario("fig09_bifurcation:quick")
    system = system_for(sc)
    assert isinstance(system, ReferenceSystem) and system.time == 0.0
    np.testing.assert_array_equal(system.state, sc.initial_state())
    system.step(3)
    assert system.time == pytest.approx(3 * system.period) and system.status == "completed"
    system.set_parameter("excitation.omega", 8.5)
    assert system.scenario.excitation.omega == 8.5
    assert system.period == pytest.approx(2 * np.pi / 8.5)
    y = np.arange(8) * 0.01 + 0.3
    system.reinit(y, t=1.25)
    np.testing.assert_array_equal(system.state, y)
    assert system.time == 1.25
    with pytest.raises(ScenarioError, match="initial_state"):
        system.reinit(np.zeros(3))
    with pytest.raises(ValueError, match="n = 0"):
        system.step(0)
    with pytest.raises(ScenarioError):
        system.set_parameter("excitation.no_such_key", 1.0)


def test_reference_two_steps_equal_two_single_steps_to_its_tolerance():
    sc = load_scenario("fig09_bifurcation:quick", {"simulation.rtol": 1e-11,
                                                   "simulation.atol": 1e-11})
    system = system_for(sc)
    y2 = system.step(2)
    system.reinit()
    system.step(1)
    np.testing.assert_allclose(system.step(1), y2, atol=1e-8)


@pytest.mark.parametrize("engine", ["mujoco", "exudyn", "pymunk"])
def test_engine_starts_at_t0_with_the_forcing_phase(engine):
    # A 2-period run equals two 1-period runs (the second starts at t0 = T > 0 from an
    # 8-state) to the engine's accuracy (measured 2e-7 .. 6e-7; the engines agree with the
    # reference to 1e-5 .. 4e-5 here); a start at the wrong forcing phase is off by ~1.
    sc = load_scenario("fig09_bifurcation:quick")
    system = system_for(sc, engine)
    assert isinstance(system, EngineSystem)
    y2 = system.step(2)
    system.reinit()
    system.step(1)
    assert system.time == pytest.approx(system.period)
    y11 = system.step(1)
    np.testing.assert_allclose(y11, y2, atol=2e-6)
    ref = system_for(sc.replace(**{"simulation.rtol": 1e-11, "simulation.atol": 1e-11}))
    np.testing.assert_allclose(ref.step(2), y2, atol=1e-4)
    system.reinit()
    y1 = system.step(1)
    system.reinit(sc.initial_state(), t=0.5 * system.period)
    assert np.max(np.abs(system.step(1) - y1)) > 0.1


def test_engine_tangents_approximate_the_reference_jacobian():
    # The period map's Jacobian columns by forward differences on MuJoCo against central
    # differences of the reference at a tight tolerance (the same model, ~1e-5 apart).
    sc = load_scenario("fig09_bifurcation:quick", {"simulation.rtol": 1e-12,
                                                   "simulation.atol": 1e-12})
    q = np.linalg.qr(np.random.default_rng(1).standard_normal((8, 2)))[0]
    engine = system_for(sc, "mujoco")
    y1, phi = engine.tangent_step(q)
    assert engine.time == pytest.approx(engine.period)
    np.testing.assert_array_equal(engine.state, y1)
    ref = system_for(sc)
    y0, h = ref.state, 1e-5
    cols = []
    for c in range(2):
        ref.reinit(y0 + h * q[:, c])
        plus = ref.step(1)
        ref.reinit(y0 - h * q[:, c])
        cols.append((plus - ref.step(1)) / (2 * h))
    exact = np.stack(cols, axis=1)
    assert np.max(np.abs(phi - exact)) < 1e-2 * np.max(np.abs(exact))


def test_engine_section_crossings_agree_with_the_reference_events():
    sc = load_scenario("fig10_poincare_quasiperiodic:quick", {"simulation.rtol": 1e-10,
                                                              "simulation.atol": 1e-10})
    plane = Hyperplane.coordinate("phi1", 0.0, 1)
    T = 2 * np.pi / sc.excitation.omega
    kw = {"t_end": 24 * T, "t_record": 4 * T, "dt_output": T / 50}
    ref = system_for(sc).section(plane, **kw)
    eng = system_for(sc, "mujoco").section(plane, **kw)
    assert eng.status == "completed" and eng.t.size == ref.t.size >= 5
    np.testing.assert_allclose(eng.t, ref.t, atol=1e-4)
    np.testing.assert_allclose(eng.points[:, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(eng.points, ref.points, atol=1e-3)
    np.testing.assert_allclose(eng.t_orbit, ref.t_orbit)
    assert np.all(np.diff(eng.t) > 0) and np.all(eng.t >= kw["t_record"])


def test_crossings_of_a_sampled_sine_in_each_sense():
    t = np.linspace(0.5, 10.0, 400)
    y = np.zeros((t.size, 8))
    y[:, 0] = np.sin(t)
    y[:, 4] = np.cos(t)
    up_t, up_y = section_crossings(t, y, Hyperplane.coordinate("l1", 0.0, 1))
    np.testing.assert_allclose(up_t, [2 * np.pi], atol=1e-6)
    np.testing.assert_allclose(up_y[:, 4], 1.0, atol=1e-6)
    down_t, _ = section_crossings(t, y, Hyperplane.coordinate("l1", 0.5, -1))
    np.testing.assert_allclose(down_t, [5 * np.pi / 6, 2 * np.pi + 5 * np.pi / 6], atol=1e-6)
    both, _ = section_crossings(t, y, Hyperplane.coordinate("l1", 0.0, 0))
    np.testing.assert_allclose(both, [np.pi, 2 * np.pi, 3 * np.pi], atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(omega=st.floats(0.5, 3.0), phase=st.floats(0.0, 2 * np.pi), level=st.floats(-0.9, 0.9))
def test_spline_crossings_match_the_exact_ones(omega, phase, level):
    t = np.linspace(0.0, 10.0, 2000)
    y = np.zeros((t.size, 8))
    y[:, 2] = np.sin(omega * t + phase)
    found, states = section_crossings(t, y, Hyperplane.coordinate("phi1", level, 1))
    # upward crossings of sin(omega t + phase) = level: omega t + phase = asin(level) + 2 pi k
    k = np.arange(-2, 10)
    exact = (np.arcsin(level) + 2 * np.pi * k - phase) / omega
    exact = exact[(exact > 1e-3) & (exact < 10.0 - 1e-3)]
    found = found[(found > 1e-3) & (found < 10.0 - 1e-3)]
    np.testing.assert_allclose(found, exact, atol=1e-7)
    np.testing.assert_allclose(states[:, 2], level, atol=1e-9)


def test_unknown_backend_fails_before_any_work():
    with pytest.raises(Exception, match="no_such_engine"):
        system_for(load_scenario("fig09_bifurcation:quick"), "no_such_engine")


def test_engine_full_spectrum_sums_to_the_phase_space_contraction():
    # Liouville on an engine: the 8 exponents from finite-difference tangents of MuJoCo's
    # period map sum to the reference's time average of tr J over the same window (the
    # contraction is nearly constant along the orbit, so the engine's slightly different
    # orbit does not matter); measured 0.07 % apart on the full quick window.
    sc = load_scenario("fig11_poincare_chaotic:quick", {"backends.mujoco.timestep": 5e-4})
    engine = system_for(sc, "mujoco")
    window = 4 * engine.period
    chk = engine.spectrum(t_total=window, n_exponents=8, transient=0.0)
    assert chk.base.status == "completed" and chk.base.exponents.size == 8
    assert engine.time == 0.0  # spectrum leaves the system where it was
    ref = system_for(sc).spectrum(t_total=window, n_exponents=8, transient=0.0)
    assert chk.base.spectrum.sum == pytest.approx(ref.base.trace_average, rel=1e-2)
