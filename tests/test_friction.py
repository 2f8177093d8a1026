"""Friction laws: energy balance of every law, the exact stick-slip model's switching, exact
stick phases and step counts, agreement of the three laws where they should agree."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.integrate import cumulative_simpson

import pendulab
from pendulab.backend import initial_vector, output_times
from pendulab.backends.reference.backend import integrate_stick_slip, trajectory_from_raw
from pendulab.integrator.rig import integrate_rig
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.friction import CoulombViscous, LuGre, StickSlip
from pendulab.models.friction import stick_slip as SS
from pendulab.models.friction.lugre import bristle_energy, presliding_parameters
from pendulab.models.generated.equations import pulley_tensions

ENERGY_CASE = {
    "rig.c": 0.8, "friction.mu": [0.02, 0.03], "friction.d": [0.2, 0.1],
    "simulation.t_end": 6.0, "simulation.dt_output": 2.5e-4, "simulation.rtol": 1e-12,
    "simulation.atol": 1e-12, "simulation.integrator": "dop853"}


def _piecewise_work(t, power, breaks):
    """Integral of power (W) over t (s), Simpson between consecutive switching times."""
    cuts = np.unique(np.concatenate([[0], np.searchsorted(t, breaks), [t.size - 1]]))
    W = np.zeros(t.size)
    for a, b in zip(cuts[:-1], cuts[1:]):
        seg = slice(a, b + 1)
        if b - a >= 2:
            W[seg] = W[a] + cumulative_simpson(power[seg], x=t[seg], initial=0.0)
        else:
            W[seg] = W[a] + np.concatenate([[0.0], np.cumsum(np.diff(t[seg]) * 0.5 * (
                power[seg][1:] + power[seg][:-1]))])
    return W


@pytest.mark.parametrize("model", ["coulomb_viscous", "stick_slip", "lugre"])
def test_energy_lost_equals_work_dissipated(model):
    """E(0) - E(t) = W_friction + W_damping to 1e-8 J (no excitation) with every law."""
    over = {**ENERGY_CASE, "friction.model": model, "friction.eps": 1e-2}
    if model == "lugre":
        # the bristle loads within z_ps / |v| ~ 1 ms after each reversal, where the dense
        # output's interpolation is off by up to 4e-6 J: sample at step ends instead
        over.update({"friction.sigma0": 300.0, "friction.sigma1": 2.0,
                     "simulation.dt_output": 2e-4, "backends.reference.land_on_eval": True})
    sc = pendulab.load_scenario("conservative", overrides=over)
    t = output_times(sc, None)
    y0 = initial_vector(sc, None)
    breaks = np.zeros(0)
    if model == "stick_slip":
        # the power has kinks at the switches: put output samples on them, integrate between
        raw = integrate_stick_slip(sc, t, y0)
        breaks = raw.events.t[raw.events.kind >= K.EV_PULLEY1]
        assert breaks.size >= 5  # the run really switches
        t = np.unique(np.concatenate([t, breaks]))
        raw = integrate_stick_slip(sc, t, y0)
        ds = trajectory_from_raw(sc, raw, 0.0)
        assert np.any(raw.modes & SS.STICK)  # and really sticks
    elif model == "lugre":
        raw = integrate_rig(sc, t, y0, land_on_eval=True)
        ds = trajectory_from_raw(sc, raw, 0.0)
    else:
        ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == "completed"
    t = ds["time"].values
    E = ds["energy"].values
    W = _piecewise_work(t, ds["power_friction"].values + ds["power_damping"].values, breaks)
    assert W[-1] > 0.1
    err = np.max(np.abs(E[0] - E - W))
    print(f"{model}: max |E(0) - E - W| = {err:.2e} J of W = {W[-1]:.3f} J")
    assert err < 1e-8
    if model == "lugre":
        iz = int(raw.p[P.IDX_Z])
        Eb = bristle_energy(sc, ds, raw.y[:, iz:iz + 2])
        assert np.max(Eb) < 1e-3 * W[-1]  # the bristles store next to nothing
        assert np.max(Eb) > 0.0


JUMP_GAP = 1e-9
"""s: a sample this long after each switch carries the power's right-hand limit there."""


def _work_across_jumps(t, power, breaks):
    """Integral of power (W) over t (s) for a power that jumps at the switching times: t holds
    each switch time b (the state before the switch) and b + JUMP_GAP (after it); Simpson
    between them, the trapezoid across each JUMP_GAP."""
    ends = np.searchsorted(t, breaks)
    starts = np.searchsorted(t, breaks + JUMP_GAP)
    lo = np.concatenate([[0], starts])
    hi = np.concatenate([ends, [t.size - 1]])
    W = np.zeros(t.size)
    for k, (a, b) in enumerate(zip(lo, hi)):
        if k > 0:  # across the gap before this piece
            W[a] = W[a - 1] + 0.5 * (t[a] - t[a - 1]) * (power[a] + power[a - 1])
        seg = slice(a, b + 1)
        if b - a >= 2:
            W[seg] = W[a] + cumulative_simpson(power[seg], x=t[seg], initial=0.0)
        elif b > a:
            W[b] = W[a] + 0.5 * (t[b] - t[a]) * (power[a] + power[b])
    return W


def _slider_power(raw) -> np.ndarray:
    """Power (W) the slider's drive puts in: (T1 - T2 sin phi1) X0'. The massless slider
    carries O2; the cable pulls it towards O1 with T1 and towards m1 with T2."""
    p = raw.p
    out = np.empty(raw.t.size)
    for i in range(raw.t.size):
        t, y, mode = float(raw.t[i]), np.ascontiguousarray(raw.y[i]), int(raw.modes[i])
        X0d = K.excitation(t, p)[1]
        qdd, T0, T_R, Fem, f1, f2 = K.accelerations(t, y, p, mode)
        T0n = T0 if p[P.ND] == 1.0 else p[P.M] * p[P.G] - Fem
        P1, Q1, _, _ = pulley_tensions(y[2], y[4], X0d, f1, f2, p[P.D1], p[P.D2], p[P.CS])
        T1 = T0 + (P1 - 1.0) * T0n + Q1
        out[i] = (T1 - (T0 + T_R) * math.sin(y[2])) * X0d
    return out


@pytest.mark.parametrize("cable_speed", ["per_pulley", "paper"])
@pytest.mark.parametrize("model", ["coulomb_viscous", "stick_slip"])
def test_energy_balance_with_the_slider_driving(model, cable_speed):
    """E(0) - E(t) + W_slider + W_em = W_friction + W_damping on the forced Fig. 8 rig: the
    reported friction power is the friction forces times the cable's true sliding speeds
    (X0' + l1' over O1 even where cable_speed "paper" feeds l1' to the law)."""
    sc = pendulab.load_scenario("fig08_friction", overrides={
        "friction.model": model, "friction.cable_speed": cable_speed,
        "friction.mu": [0.02, 0.03], "friction.d": [0.2, 0.1], "friction.eps": 1e-2,
        "simulation.t_end": 4.0, "simulation.dt_output": 2.5e-4, "simulation.rtol": 1e-12,
        "simulation.atol": 1e-12, "simulation.integrator": "dop853"})
    t = output_times(sc, None)
    y0 = initial_vector(sc, None)
    breaks = np.zeros(0)
    if model == "stick_slip":
        raw = integrate_stick_slip(sc, t, y0)
        breaks = raw.events.t[raw.events.kind >= K.EV_PULLEY1]
        assert breaks.size >= 5
        # the tensions jump at a switch while the slider moves: sample both sides
        t = np.unique(np.concatenate([t, breaks, breaks + JUMP_GAP]))
        raw = integrate_stick_slip(sc, t, y0)
        again = raw.events.t[raw.events.kind >= K.EV_PULLEY1]
        np.testing.assert_allclose(again, breaks, rtol=0, atol=1e-12)
        breaks = again
    else:
        raw = integrate_rig(sc, t, y0)
    ds = trajectory_from_raw(sc, raw, 0.0)
    assert ds.attrs["status"] == "completed"
    t = ds["time"].values
    E = ds["energy"].values
    p_in = _slider_power(raw) + ds["power_em"].values
    W_in = _work_across_jumps(t, p_in, breaks)
    W_out = _work_across_jumps(t, ds["power_friction"].values + ds["power_damping"].values,
                               breaks)
    err = np.max(np.abs(E[0] - E + W_in - W_out))
    print(f"{model}, {cable_speed}: max |E(0) - E + W_in - W_out| = {err:.2e} J")
    assert err < 1e-6  # Simpson on 2.5e-4 s samples; the old l1' bookkeeping missed 0.5 J
    if cable_speed == "paper":
        # the law's speed l1' at both pulleys would book T_R l1' instead: a joule off
        W_law = _work_across_jumps(t, ds["friction"].values * ds["l1_dot"].values, breaks)
        W_friction = _work_across_jumps(t, ds["power_friction"].values, breaks)
        assert abs(W_law[-1] - W_friction[-1]) > 0.1


@functools.cache
def _slip_scenarios():
    """fig08 with the exact law and with tanh at eps = 1e-9 (tanh(v / eps) = +-1 exactly for
    |v| > 1e-7 m/s)."""
    over = {"friction.mu": [0.02, 0.03]}
    return (pendulab.load_scenario("fig08_friction", overrides={
                **over, "friction.model": "stick_slip"}),
            pendulab.load_scenario("fig08_friction", overrides={**over, "friction.eps": 1e-9}))


@given(l1_dot=st.floats(-2.0, 2.0), t=st.floats(0.0, 1.0), phi1=st.floats(0.2, 1.0))
def test_models_rhs_of_stick_slip_slips_the_way_the_state_moves(l1_dot, t, phi1):
    """pendulab.models.rhs picks each bearing's slip direction from its own sliding speed
    (v1 = X0'(t) + l1', v2 = l1'), as the tanh law does away from zero speed (regression: it
    used the +mu mode whatever the state)."""
    from pendulab.models import rhs

    exact, tanh = _slip_scenarios()
    X0d = K.excitation(t, P.pack(exact).p)[1]
    assume(min(abs(l1_dot), abs(X0d + l1_dot)) > 1e-3)
    y = [0.49, 0.1, phi1, -0.5, l1_dot, 0.0, 0.3, 0.0]
    np.testing.assert_allclose(rhs(exact, t, y), rhs(tanh, t, y), rtol=1e-12, atol=1e-12)


def test_models_rhs_of_stick_slip_sticks_where_the_capacity_holds():
    """A rig at rest whose static friction holds it: l1'' = 0 exactly (the tanh law, whose
    coefficient vanishes at rest, lets it slide)."""
    from pendulab.models import rhs, tensions

    over = {"friction.mu": [0.3, 0.3], "excitation.f0": 0.0}
    y = [0.49, 0.1, math.pi / 6, -math.pi / 6, 0.0, 0.0, 0.0, 0.0]
    sc = pendulab.load_scenario("fig08_friction", overrides={
        **over, "friction.model": "stick_slip"})
    assert rhs(sc, 0.0, y)[4] == 0.0
    assert tensions(sc, 0.0, y)["qdd"][0] == 0.0
    tanh = pendulab.load_scenario("fig08_friction", overrides=over)
    assert abs(rhs(tanh, 0.0, y)[4]) > 0.01


@pytest.fixture(scope="module")
def fig08_mu002():
    sc = pendulab.load_scenario("fig08_friction:stick_slip", overrides={
        "friction.mu": [0.02, 0.02]})
    t = output_times(sc, None)
    raw = integrate_stick_slip(sc, t, initial_vector(sc, None))
    return sc, raw


def test_stick_slip_fig08_60s_without_step_collapse(fig08_mu002):
    sc, raw = fig08_mu002
    assert sc.simulation.t_end == 60.0
    assert raw.status == "completed"
    assert raw.n_rhs < 60_000  # measured ~18k; the plain sgn needs millions for 1.5 s
    assert np.sum(raw.events.kind >= K.EV_PULLEY1) > 100


def test_plain_sgn_collapses_the_step_size_where_stick_exists():
    """Unforced Fig. 8 rig (genuine stick): an (almost) exact sgn in the smooth integrator
    chatters through every stick (measured ~9e5 RHS evaluations for 30 s), the event-switched
    model needs ~7e3. With the forcing there is no stick and no collapse (~3e4 vs ~2e4)."""
    over = {"friction.mu": [0.02, 0.02], "excitation.f0": 0.0, "simulation.t_end": 30.0}
    sgn = pendulab.simulate(pendulab.load_scenario("fig08_friction", overrides={
        **over, "friction.eps": 1e-13}))
    ss = pendulab.simulate(pendulab.load_scenario("fig08_friction", overrides={
        **over, "friction.model": "stick_slip"}))
    assert ss.attrs["status"] == "completed"
    assert sgn.attrs["n_rhs"] > 50 * ss.attrs["n_rhs"]


def test_stick_phases_are_exactly_flat(fig08_mu002):
    _, raw = fig08_mu002
    st = (raw.modes & SS.STICK2) != 0
    assert st.sum() >= 2
    assert np.all(raw.y[st, 4] == 0.0)
    from pendulab.models.friction.stick_slip import stick_intervals

    for a, b in stick_intervals(raw.t, raw.modes):
        seg = (raw.t >= a) & (raw.t <= b)
        assert np.all(raw.y[seg, 0] == raw.y[seg, 0][0])


def test_forced_fig08_has_no_long_stick(fig08_mu002):
    """docs/errata.md: the Fig. 8 forcing (tension swing M f0 w^2 ~ 12.7 N against a friction
    capacity of 0.3-0.7 N) leaves no room for the paper's long flat segments; the bearings do
    stick, but briefly (a law that never sticks fails here)."""
    _, raw = fig08_mu002
    spans = [b - a for a, b in SS.stick_intervals(raw.t, raw.modes, SS.STICK)]
    assert spans  # measured: one sampled stick of O2, 0.025 s, in 60 s
    assert max(spans) < 0.1


def _final_l1(model, extra=None):
    over = {"friction.mu": [0.02, 0.02], "excitation.f0": 0.0, "simulation.t_end": 30.0,
            "friction.model": model, **(extra or {})}
    ds = pendulab.simulate(pendulab.load_scenario("fig08_friction", overrides=over))
    assert ds.attrs["status"] == "completed"
    return ds


def test_unforced_genuine_stick_and_agreement_of_the_three_laws():
    ss = _final_l1("stick_slip")
    l1d = ss["l1_dot"].values
    t = ss["time"].values
    from pendulab.plots import stick_phases

    spans = stick_phases(t, l1d, exact=True)
    assert max(t[b] - t[a] for a, b in spans) > 0.5  # genuine, long stick phases
    tanh = _final_l1("coulomb_viscous", {"friction.eps": 1e-4})
    s0, s1 = presliding_parameters(0.02, 35.0, 5.0)
    lugre = _final_l1("lugre", {"friction.sigma0": s0, "friction.sigma1": s1})
    finals = np.array([ds["l1"].values[-1] for ds in (ss, tanh, lugre)])
    # measured: 0.18399 (exact), 0.18321 (tanh 1e-4), 0.18476 (LuGre, z_ps = 10 um)
    assert np.all(np.abs(finals - finals[0]) < 1e-3)
    # the event-switched model is the cheapest
    assert ss.attrs["n_rhs"] < tanh.attrs["n_rhs"] < 200_000


def test_laws_agree_at_high_sliding_speed():
    sc = pendulab.load_scenario("fig08_friction", overrides={"friction.mu": [0.01, 0.02]})
    cv = CoulombViscous.from_scenario(sc)
    lg = LuGre.from_scenario(sc)
    ss = StickSlip.from_scenario(sc)
    for v in (0.05, 0.5, -0.3):
        for i in (1, 2):
            mu = sc.friction.mu[i - 1] * np.sign(v)
            assert cv.coefficient(v, i) == pytest.approx(mu, rel=1e-12)
            assert ss.slip_coefficient(v, i) == mu
            z = lg.steady_deflection(v, i)
            assert lg.coefficient(z, v, i) == pytest.approx(mu, rel=1e-9)
            assert lg.bristle_rate(z, v, i) == pytest.approx(0.0, abs=1e-12)
    # trajectories: sliding fast in one direction (no reversal in 0.2 s), same motion
    base = {"friction.mu": [0.02, 0.02], "excitation.f0": 0.0, "initial.l1_dot": 1.0,
            "simulation.t_end": 0.2, "simulation.rtol": 1e-10, "simulation.atol": 1e-10}
    out = {}
    for model, extra in (("coulomb_viscous", {}), ("stick_slip", {}),
                         ("lugre", {"friction.sigma0": 2000.0, "friction.sigma1": 10.0})):
        sc = pendulab.load_scenario("fig08_friction", overrides={
            **base, "friction.model": model, **extra})
        ds = pendulab.simulate(sc)
        assert np.all(ds["l1_dot"].values > 0.1)
        out[model] = ds["l1"].values
    assert np.max(np.abs(out["stick_slip"] - out["coulomb_viscous"])) < 1e-9
    # the bristle needs z_ps / v ~ 1e-5 s to load: a ~1e-7 m head start, nothing more
    assert np.max(np.abs(out["lugre"] - out["stick_slip"])) < 1e-6


def test_tension_jump_wrapper_matches_the_pulley_law():
    sc = pendulab.load_scenario("fig08_friction", overrides={
        "friction.mu": [0.01, 0.02], "friction.d": [0.3, 0.1], "friction.eps": 1e-3})
    cv = CoulombViscous.from_scenario(sc)
    phi1, l1d, X0d, T0 = 0.4, 0.2, -0.1, 20.0
    v1, v2 = X0d + l1d, l1d
    T = T0
    for mu, d, v, w in ((0.01, 0.3, v1, np.sqrt(2.0)), (0.02, 0.1, v2,
                                                         np.sqrt(2 * (1 - np.sin(phi1))))):
        kappa = mu * np.tanh(v / 1e-3) * w
        T = ((2 + kappa) * T + 2 * d * v) / (2 - kappa)
    assert cv.tension_jump(phi1, l1d, X0d, T0) == pytest.approx(T - T0, rel=1e-12)
    assert cv.coefficients(l1d, X0d) == pytest.approx(
        (0.01 * np.tanh(v1 / 1e-3), 0.02 * np.tanh(v2 / 1e-3)), rel=1e-12)


def test_stick_needs_exactly_the_static_capacity():
    """At the release event the needed coefficient equals mu_s (static_ratio 1.5)."""
    sc = pendulab.load_scenario("fig08_friction", overrides={
        "friction.model": "stick_slip", "friction.mu": [0.02, 0.02],
        "friction.static_ratio": 1.5, "excitation.f0": 0.0, "simulation.t_end": 10.0})
    t = output_times(sc, None)
    raw = integrate_stick_slip(sc, t, initial_vector(sc, None))
    ss = StickSlip.from_scenario(sc)
    checked = 0
    for te, k, ye in zip(raw.events.t, raw.events.kind, raw.events.y):
        if k != K.EV_PULLEY2:
            continue
        m = int(raw.modes[min(np.searchsorted(raw.t, te), raw.t.size - 1) - 1])
        if m & SS.STICK:
            st = ss.state(te, ye, SS.STICK)
            assert abs(st["f2"]) == pytest.approx(0.03, abs=1e-9)
            checked += 1
    assert checked >= 1


def test_cli_writes_the_fig08_family_plot(tmp_path):
    from pendulab.cli import main

    assert main(["run", "fig08_friction:quick", "-o", str(tmp_path)]) == 0
    png = tmp_path / "family_l1.png"
    assert png.exists() and png.stat().st_size > 10_000
