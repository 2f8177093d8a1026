"""The reference model's equations: an independent derivation, Newton's laws, the swinging
Atwood machine, energy conservation and the energy balance with dissipation."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

import pendulab
from pendulab.models import geometry
from pendulab.scenario import Scenario


def _case_scenario(case) -> Scenario:
    ov = {f"rig.{k}": v for k, v in case["rig"].items()}
    ov.update({f"excitation.{k}": v for k, v in case["excitation"].items()})
    ov.update({f"friction.{k}": v for k, v in case["friction"].items()})
    ov["initial.l1"] = case["y"][0]
    return Scenario().replace(**ov)


def test_reference_states_from_independent_derivation(data_dir):
    cases = json.loads((data_dir / "reference_states.json").read_text())["cases"]
    assert len(cases) >= 4
    for case in cases:
        sc = _case_scenario(case)
        ydot = pendulab.models.rhs(sc, case["t"], case["y"])
        ref = np.asarray(case["ydot"])
        np.testing.assert_allclose(ydot, ref, rtol=1e-11, atol=1e-11)
        T = pendulab.models.tensions(sc, case["t"], case["y"])
        assert T["T0"] == pytest.approx(case["tension_M_side"], rel=1e-11)
        assert T["T2"] == pytest.approx(case["tension_m1_side"], rel=1e-11)
        E = pendulab.models.energy(sc, case["t"], case["y"])
        assert E == pytest.approx(case["energy_T_plus_U"], rel=1e-12)


def _random_states(rng, n):
    for _ in range(n):
        y = np.array([
            rng.uniform(0.3, 2.0), rng.uniform(-0.1, 0.2), rng.uniform(-1.0, 1.0),
            rng.uniform(-1.2, 1.2), rng.normal(0, 0.5), rng.normal(0, 0.5),
            rng.normal(0, 1.5), rng.normal(0, 2.0)])
        yield y, rng.uniform(0, 10)


@pytest.mark.parametrize("friction", [
    {"friction.model": "none"},
    {"friction.model": "coulomb_viscous", "friction.mu": [0.05, 0.08],
     "friction.d": [0.3, 0.2], "friction.eps": 0.05},
    {"friction.model": "coulomb_viscous", "friction.mu": [0.05, 0.08],
     "friction.d": [0.3, 0.2], "friction.eps": 0.05, "friction.normal_tension": "quasi_static",
     "friction.cable_speed": "paper"},
])
def test_newton_form_cross_check(friction):
    """Point-mass accelerations from forces equal those of the generalized solution."""
    rng = np.random.default_rng(7)
    base = Scenario().replace(**{"rig.Ln": 8.0, "excitation.f0": 0.05, **friction})
    r = base.rig
    for y, t in _random_states(rng, 100):
        sc = base
        T = pendulab.models.tensions(sc, t, y)
        qdd = T["qdd"]
        exc = sc.excitation
        ph = exc.omega * t + exc.theta
        X0dd = -exc.f0 * exc.omega**2 * np.sin(ph)
        acc = geometry.accelerations(y[:4], y[4:], qdd, X0dd, r.l20)
        l1, l2, phi1, phi2 = y[:4]
        e1 = np.array([np.sin(phi1), np.cos(phi1)])
        e2 = np.array([np.sin(phi2), np.cos(phi2)])
        T3 = r.k * l2 + r.c * y[5]
        T0, T2, Fem = T["T0"], T["T2"], T["F_em"]
        # M (vertical, Y down): M yM'' = M g - T0 - F_em
        lhs_M = r.M * acc["ayM"]
        rhs_M = r.M * r.g - T0 - Fem
        # m2: pulled back towards m1 by the link tension
        lhs_2 = r.m2 * np.array([acc["ax2"], acc["ay2"]])
        rhs_2 = r.m2 * np.array([0.0, r.g]) - T3 * e2
        # m1: cable towards O2 (tension T2 on the m1 side), link towards m2
        lhs_1 = r.m1 * np.array([acc["ax1"], acc["ay1"]])
        rhs_1 = r.m1 * np.array([0.0, r.g]) - T2 * e1 + T3 * e2
        scale = r.M * r.g + abs(T0) + abs(T2) + abs(T3) + 1.0
        assert abs(lhs_M - rhs_M) <= 1e-10 * scale
        np.testing.assert_allclose(lhs_2, rhs_2, atol=1e-10 * scale)
        np.testing.assert_allclose(lhs_1, rhs_1, atol=1e-10 * scale)


def test_connection_none_is_the_swinging_atwood_machine():
    """(M + m) r'' = m r th'^2 - g (M - m cos th);  r th'' + 2 r' th' + g sin th = 0."""
    sc = pendulab.load_scenario("sam_limit")
    r = sc.rig
    rng = np.random.default_rng(3)
    for _ in range(50):
        rr, th, rd, thd = rng.uniform(0.2, 3), rng.uniform(-3, 3), rng.normal(), rng.normal()
        y = np.array([rr, 0.0, th, 0.0, rd, 0.0, thd, 0.0])
        d = pendulab.models.rhs(sc, 0.0, y)
        rdd = (r.m1 * rr * thd**2 - r.g * (r.M - r.m1 * np.cos(th))) / (r.M + r.m1)
        thdd = -(2 * rd * thd + r.g * np.sin(th)) / rr
        assert d[4] == pytest.approx(rdd, rel=1e-13, abs=1e-13)
        assert d[6] == pytest.approx(thdd, rel=1e-13, abs=1e-13)
        assert d[5] == 0.0 and d[7] == 0.0


def test_mass_matrix_determinant_matches_closed_form():
    from pendulab.models.generated.equations import eom_spring

    rng = np.random.default_rng(1)
    M, m1, m2, l20 = 1.3, 0.7, 0.4, 0.5
    for _ in range(20):
        l1, l2, p1, p2 = rng.uniform(0.2, 2), rng.uniform(-0.1, 0.3), rng.normal(), rng.normal()
        A, _ = eom_spring(l1, l2, p1, p2, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                          M, m1, m2, l20, 80.0, 1.0, 9.81, 1.0, 5.0, 0, 0, 1, 1)
        assert np.allclose(A, A.T, rtol=1e-14, atol=1e-14)
        ref = l1**2 * m1 * m2**2 * (M + m1) * (l20 + l2) ** 2
        assert np.linalg.det(A) == pytest.approx(ref, rel=1e-10)


@pytest.mark.parametrize("method", ["dopri5", "dop853"])
def test_conservative_energy_drift_compiled(method):
    sc = pendulab.load_scenario("conservative", overrides={
        "simulation.rtol": 1e-12, "simulation.atol": 1e-12, "simulation.t_end": 100.0,
        "simulation.integrator": method, "simulation.dt_output": 0.05})
    ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == "completed"
    E = ds["energy"].values
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-9


def test_conservative_energy_drift_scipy():
    sc = pendulab.load_scenario("conservative", overrides={
        "simulation.rtol": 1e-12, "simulation.atol": 1e-12, "simulation.t_end": 100.0,
        "simulation.integrator": "scipy_dop853", "simulation.dt_output": 0.05})
    ds = pendulab.simulate(sc)
    E = ds["energy"].values
    assert ds.attrs["status"] == "completed"
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-9


@pytest.mark.parametrize("extra", [
    {},
    {"coils.enabled": True, "coils.center": 3.02, "coils.current": 1.0},
    {"friction.normal_tension": "quasi_static"},
])
def test_energy_lost_equals_work_dissipated(extra):
    """E(t) - E(0) = W_em - W_friction - W_damping, to 1e-8 J (no excitation)."""
    sc = pendulab.load_scenario("conservative", overrides={
        "rig.c": 0.8, "friction.model": "coulomb_viscous", "friction.mu": [0.02, 0.03],
        "friction.d": [0.2, 0.1], "friction.eps": 1e-2, "simulation.t_end": 10.0,
        "simulation.dt_output": 2.5e-4, "simulation.rtol": 1e-12, "simulation.atol": 1e-12,
        "simulation.integrator": "dop853", **extra})
    ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == "completed"
    t = ds["time"].values
    E = ds["energy"].values
    lost = E[0] - E
    diss = cumulative_simpson(ds["power_friction"].values + ds["power_damping"].values, x=t,
                              initial=0.0)
    w_em = cumulative_simpson(ds["power_em"].values, x=t, initial=0.0)
    assert diss[-1] > 0.1  # the test means something: a joule-scale dissipation
    if extra.get("coils.enabled"):
        assert abs(w_em).max() > 0.01
    np.testing.assert_allclose(lost + w_em, diss, atol=1e-8)
