"""The analyses applied to the rig: the kernel's analysis path and Jacobian, stroboscopic map,
sections, exponents."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pendulab import load_scenario
from pendulab.analysis.lyapunov import lyapunov_spectrum
from pendulab.analysis.orbit_diagram import OrbitContext, orbit_chains, orbit_point, parse_values
from pendulab.analysis.poincare import Hyperplane
from pendulab.analysis.rig_lyapunov import EXPONENT_CONVENTION, rig_spectrum
from pendulab.analysis.stroboscopic import poincare_section, stroboscopic_map
from pendulab.errors import ScenarioError
from pendulab.integrator.rig import analysis_path, integrate_rig, rig_equations
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.parameters import pack

FIG9 = "fig09_bifurcation"


def _taut_states(sc, rng, n=5):
    """(t, y) pairs near the scenario's initial state, reduced coordinates zeroed."""
    for _ in range(n):
        y = np.array(sc.initial_state()) + 0.1 * rng.standard_normal(8)
        if sc.rig.connection != "spring":
            y[[1, 5]] = 0.0
        if sc.rig.connection == "none":
            y[[3, 7]] = 0.0
        yield float(rng.uniform(0, 5)), y


SMOOTH_BILATERAL = [
    {},
    {"friction.model": "none"},
    {"friction.cable_speed": "paper", "friction.d": [0.05, 0.02]},
    {"rig.connection": "cable", "rig.link": "bilateral"},
    {"rig.connection": "none"},
]


@pytest.mark.parametrize("overrides", SMOOTH_BILATERAL)
def test_analysis_path_equals_the_reference_path_to_round_off(overrides):
    """The two arithmetics of kernel.rhs (pivoted LU, scalar LDL^T) solve one system."""
    sc = load_scenario(FIG9, overrides)
    assert analysis_path(sc)
    p_ref = pack(sc).p
    p_ana = rig_equations(sc, analysis=True).p
    assert p_ana[P.ANALYSIS_PATH] == 1.0 and p_ref[P.ANALYSIS_PATH] == 0.0
    for t, y in _taut_states(sc, np.random.default_rng(0)):
        d_ref, d = np.zeros(8), np.zeros(8)
        K.rhs(t, y, p_ref, 0, d_ref)
        K.rhs(t, y, p_ana, 0, d)
        np.testing.assert_allclose(d, d_ref, rtol=1e-12, atol=1e-12)
        g_ref, g = np.ones(K.N_EVENTS), np.ones(K.N_EVENTS)
        K.events(t, y, p_ref, 0, g_ref)
        K.events(t, y, p_ana, 0, g)
        assert g[K.EV_CABLE] == 1.0 and g_ref[K.EV_CABLE] != 1.0  # no tension watch
        keep = np.arange(K.N_EVENTS) != K.EV_CABLE
        np.testing.assert_array_equal(g[keep], g_ref[keep])


@pytest.mark.parametrize("overrides", SMOOTH_BILATERAL)
def test_jacobian_matches_central_differences_of_the_rhs(overrides):
    sc = load_scenario(FIG9, overrides)
    p = pack(sc).p
    active = [0, 1, 2, 3] if sc.rig.connection == "spring" else (
        [0, 2, 3] if sc.rig.connection == "cable" else [0, 2])
    cols = active + [4 + a for a in active]
    for t, y in _taut_states(sc, np.random.default_rng(1), n=3):
        J = np.zeros((8, 8))
        K.jacobian(t, y, p, J)
        fd = np.zeros((8, 8))
        for c in cols:
            h = 1e-6 * max(1.0, abs(y[c]))
            yp, ym = y.copy(), y.copy()
            yp[c] += h
            ym[c] -= h
            dp, dm = np.zeros(8), np.zeros(8)
            K.rhs(t, yp, p, 0, dp)
            K.rhs(t, ym, p, 0, dm)
            fd[:, c] = (dp - dm) / (2 * h)
        np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-4 * np.max(np.abs(J)))


def test_rhs_tangent_carries_the_jacobian_and_its_trace():
    sc = load_scenario(FIG9)
    p = rig_equations(sc, analysis=True).p
    rng = np.random.default_rng(2)
    k = 3
    t, y = next(_taut_states(sc, rng, n=1))
    Y = np.zeros(K.tangent_size(k))
    Y[:8] = y
    Phi = rng.standard_normal((8, k))
    Y[8:8 + 8 * k] = Phi.ravel()
    dY, d, J = np.zeros(Y.size), np.zeros(8), np.zeros((8, 8))
    K.rhs_tangent(t, Y, p, 0, dY)
    K.rhs(t, y, p, 0, d)
    K.jacobian(t, y, p, J)
    np.testing.assert_array_equal(dY[:8], d)
    np.testing.assert_allclose(dY[8:8 + 8 * k].reshape(8, k), J @ Phi, rtol=1e-13, atol=1e-12)
    assert dY[-1] == pytest.approx(np.trace(J), rel=1e-14)


def test_analysis_path_and_tangents_refuse_slack_and_lugre():
    for over in ({"rig.cable": "unilateral"}, {"friction.model": "lugre"}):
        sc = load_scenario(FIG9, over)
        assert not analysis_path(sc)
        assert rig_equations(sc, analysis=True).p[P.ANALYSIS_PATH] == 0.0  # general path
        with pytest.raises(ScenarioError, match="variational equations"):
            rig_equations(sc, tangents=1)


def test_stroboscopic_samples_land_on_the_periods_and_match_the_reference():
    sc = load_scenario(FIG9, {"excitation.omega": 8.3})
    res = stroboscopic_map(sc, periods=30, record_from=10, rtol=1e-11, atol=1e-11)
    T = 2 * math.pi / 8.3
    assert res.completed and res.n[0] == 11 and res.n[-1] == 30
    np.testing.assert_allclose(res.t, res.n * T, rtol=0, atol=1e-12)
    # the reference path (LDL^T, tension watched) against the analysis path: their difference
    # is a draw of the two runs' integration errors as the orbit amplifies them, max over the
    # samples 1.8e-8 - 6.2e-7 over the tolerances 1e-11 (1 + j 1e-3), j < 12 (the equations of
    # 3fc39d4), 3.4e-9 - 5.5e-7 (the simplified ones); at j = 0 5.8e-8 and 4.1e-7
    ref = integrate_rig(sc, np.arange(1, 31) * T, np.array(sc.initial_state()),
                        land_on_eval=True, t0=0.0, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(res.y, ref.y[10:, :8], atol=1e-6)
    np.testing.assert_array_equal(res.y_final, res.y[-1])


def test_poincare_crossings_lie_on_the_plane_in_the_chosen_sense():
    sc = load_scenario(FIG9)
    sec = Hyperplane.coordinate("phi1", 0.0, +1)
    out = poincare_section(sc, sec, t_end=30.0, t_record=5.0, dt_output=0.05)
    assert out.status == "completed" and out.t.size > 10
    assert np.all(out.t >= 5.0)
    np.testing.assert_allclose(out.points[:, 2], 0.0, atol=1e-9)
    assert np.all(out.points[:, 6] > 0.0)
    down = poincare_section(sc, Hyperplane.coordinate("phi1", 0.0, -1), t_end=30.0,
                            t_record=5.0)
    assert np.all(down.points[:, 6] < 0.0)
    assert abs(down.t.size - out.t.size) <= 1


def test_liouville_sum_of_exponents_equals_mean_trace():
    sc = load_scenario(FIG9, {"excitation.omega": 8.5})
    r = rig_spectrum(sc, t_total=10.0, transient=2.0, n_exponents=8, rtol=1e-10, atol=1e-10)
    assert r.status == "completed"
    lam = r.exponents
    assert np.all(np.diff(lam) <= 0)
    # The sum is the mean contraction rate, about -2.6 1/s here; both are exact integrals.
    assert r.trace_average < -1.0
    assert abs(r.spectrum.sum - r.trace_average) < 1e-6 * abs(r.trace_average)
    assert r.convention == EXPONENT_CONVENTION and "no structural zero" in r.convention


def test_compiled_qr_loop_agrees_with_the_generic_code():
    sc = load_scenario(FIG9, {"excitation.omega": 8.908})
    p = pack(sc).p
    y0 = np.array(sc.initial_state())

    def f(t, y):
        d = np.zeros(8)
        K.rhs(t, y, p, 0, d)
        return d

    def jac(t, y):
        J = np.zeros((8, 8))
        K.jacobian(t, y, p, J)
        return J

    kw = {"t_total": 3.0, "dt": 0.1, "transient": 0.5, "n_exponents": 8}
    fast = rig_spectrum(sc, y0=y0, rtol=1e-11, atol=1e-11, **kw)
    slow = lyapunov_spectrum(f, jac, y0, rtol=1e-11, atol=1e-11, **kw)
    np.testing.assert_allclose(fast.exponents, slow.exponents, atol=2e-5)
    np.testing.assert_allclose(fast.spectrum.running[-1], slow.running[-1], atol=2e-5)


def test_gap_is_recorded_where_the_lower_bound_ends_the_run():
    # M far heavier than m1 + m2 hauls m1 up to the pulley within a few periods
    # (phi1' grows like 1/l1^2 as l1 -> 0: the run ends at the bound or where the step
    # collapses just before it; both are gaps).
    ctx = OrbitContext(load_scenario(FIG9, {"sweep.periods": 60, "sweep.record_from": 10,
                                            "rig.M": 3.0, "simulation.max_steps": 20000}))
    res = orbit_point({"excitation.omega": 7.9}, None, ctx)
    assert res.attrs["gap"]
    assert res.attrs["status"] != "completed"
    assert res.attrs["periods_done"] < 60 and res.attrs["period"] == -1
    assert res.final_state is None  # a gap hands on its own (fresh) start
    assert res.data["l1"].shape == (50,)
    assert np.isnan(res.data["l1"][-1])


def test_orbit_point_with_exponents_and_continuation():
    ctx = OrbitContext(load_scenario(FIG9, {"sweep.periods": 40, "sweep.record_from": 20,
                                            "lyapunov.transient": 1.0}), lyapunov=2)
    a = orbit_point({"excitation.omega": 8.3}, None, ctx)
    assert a.attrs["status"] == "completed" and a.attrs["start"] == "fresh"
    assert a.data["state"].shape == (20, 8)
    np.testing.assert_array_equal(a.final_state, a.data["state"][-1])
    assert a.data["lyapunov"].shape == (2,) and np.all(np.isfinite(a.data["lyapunov_error"]))
    assert a.data["lyapunov_flagged"].dtype == bool
    b = orbit_point({"excitation.omega": 8.31}, a.final_state, ctx)
    assert b.attrs["start"] == "continued"
    # continuation starts where the previous value ended (the phase reset keeps the phase)
    assert abs(b.data["l1"][0] - a.final_state[0]) < 0.5


def test_checked_spectrum_flags_moving_exponents(monkeypatch):
    import pendulab.analysis.rig_lyapunov as RLm
    from pendulab.analysis.lyapunov import LyapunovResult

    def fake(scenario, *, rtol=None, atol=None, **kw):
        # the tighter rerun moves lambda1 by 0.02 (error 0.005) and lambda2 by 0.001 only
        lam = np.array([0.025, -0.5]) if rtol == 1e-9 else np.array([0.005, -0.501])
        err = np.array([0.005, 0.005])
        spec = LyapunovResult(lam, err, float(lam.sum()), 0.0, np.ones(1), lam[None], 1.0, 0.1,
                              np.zeros(8), np.eye(8)[:, :2])
        return RLm.RigLyapunovResult(spec, float(lam.sum()), "completed", 0.0, 1.0, rtol, atol,
                                     1e-4, 0, 0.0)

    monkeypatch.setattr(RLm, "rig_spectrum", fake)
    chk = RLm.checked_spectrum(load_scenario(FIG9), checks=("tolerance",), rtol=1e-9,
                               atol=1e-9, t_total=1.0)
    np.testing.assert_allclose(chk.delta, [0.02, 0.001], rtol=1e-9)
    assert chk.flagged.tolist() == [True, False] and not chk.converged
    assert chk.checks["tolerance"].rtol == pytest.approx(1e-10)


def test_chain_builders_and_values():
    assert parse_values("7.9:8.996:250")[61] == pytest.approx(8.168, abs=5e-4)
    assert parse_values("8.0, 8.1") == [8.0, 8.1]
    up_down = orbit_chains("excitation.omega", [1.0, 2.0, 3.0])
    assert [[p.params["excitation.omega"] for p in c] for c in up_down] == [[1, 2, 3], [3, 2, 1]]
    grid = orbit_chains("excitation.omega", [1.0, 2.0], param2="excitation.f0",
                        values2=[0.01, 0.02])
    assert len(grid) == 2 and all(len(c) == 2 for c in grid)
    fresh = orbit_chains("excitation.omega", [1.0, 2.0], continuation=False)
    assert len(fresh) == 2


def test_paper_tension_variant_uses_the_row_scale_of_the_generated_equations():
    """The dynamic closure A00 += s0 (P2 - 1) M validates the scale the T_t0 variant uses."""
    from pendulab.analysis import paper_variants as PV
    from pendulab.models.generated.equations import pulley_tensions

    sc = load_scenario(FIG9, {"friction.mu": [0.05, 0.05]})
    y = np.array(sc.initial_state())
    y[4] = 0.3
    pd = pack(sc).p
    pq = pack(PV.variant_scenario(sc, ("tension",))).p
    _, X0d, X0dd = K.excitation(0.3, pd)
    f1, f2, _, _ = K.friction_coefficients(y, X0d, pd)
    Ad, _ = K._eom(0, y, X0d, X0dd, 0.0, f1, f2, pd, pd[0])
    Aq, bq = K._eom(0, y, X0d, X0dd, 0.0, f1, f2, pq, pq[0])
    _, bq1 = K._eom(0, y, X0d, X0dd, 1.0, f1, f2, pq, pq[0])
    _, _, P2, _ = pulley_tensions(y[2], y[4], X0d, f1, f2, 0.0, 0.0, 1.0)
    s0 = (bq1[0] - bq[0]) / P2
    assert Ad[0, 0] - Aq[0, 0] == pytest.approx(s0 * (P2 - 1.0) * sc.rig.M, rel=1e-9)
    d = np.zeros(8)
    PV.rhs_paper_tension(0.3, y, pq, 0, d)
    dq = np.zeros(8)
    K.rhs(0.3, y, pq, 0, dq)
    assert 0 < np.max(np.abs(d - dq)) < 0.05  # the -m1 l1'' term: small, but there
    assert PV.variant_scenario(sc, ("phase",)).excitation.theta == 0.0


def test_period_detection_wraps_whirling_angles():
    from pendulab.analysis.orbit_diagram import _period_of

    n = np.arange(200)
    y = np.zeros((200, 8))
    y[:, 0] = 0.6 + 0.1 * (n % 2)  # period 2 in l1
    y[:, 2] = 0.3 + 2 * np.pi * n  # m1 whirls one turn per forcing period
    assert _period_of(y, 32) == 2
    y[:, 0] = 0.6 + 0.3 * np.sin(0.1 * np.sqrt(2) * n)  # quasi-periodic drift of l1
    assert _period_of(y, 32) == 0


def test_continued_points_are_deterministic_across_processes():
    """A continued orbit point gives bit-identical samples in fresh processes (a regression
    test: unwritten event slots once made the integrator fire spurious events at random)."""
    import subprocess
    import sys

    code = ("from pendulab.analysis.orbit_diagram import OrbitContext, orbit_point\n"
            "from pendulab import load_scenario\n"
            "ctx = OrbitContext(load_scenario('fig09_bifurcation', {'sweep.periods': 300, "
            "'sweep.record_from': 290}))\n"
            "r0 = orbit_point({'excitation.omega': 8.1}, None, ctx)\n"
            "r1 = orbit_point({'excitation.omega': 8.4}, r0.final_state, ctx)\n"
            "print(repr(float(r1.data['l1'][-1])), repr(float(r1.data['state'][-1, 7])))\n")
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=300).stdout for _ in range(3)}
    assert len(outs) == 1 and outs.pop().strip()
