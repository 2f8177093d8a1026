"""Continuation of periodic orbits against closed forms and brute force: the Mathieu
equation's period-doubling points (Mathieu characteristic values), a damped linear oscillator
(analytic multipliers and steady state), the Duffing oscillator's folds (the jumps of upward
and downward frequency sweeps) and the logistic map's period-doubling cascade (closed-form
period-2 orbit)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.special import mathieu_a, mathieu_b

from pendulab.analysis.continuation import (
    IteratedMap,
    MapValue,
    NewtonStatus,
    PeriodMapError,
    continue_branch,
    continue_orbits,
    solve_orbit,
    switch_period_doubling,
)

# --- Mathieu: y'' + (a - 2 q cos 2t) y = 0, period pi -------------------------------------


@pytest.mark.parametrize(("q", "a_start", "a_stop"), [(1.0, -0.3, 3.0), (3.0, -2.81, 2.9)])
def test_mathieu_period_doubling_points_are_the_characteristic_values(q, a_start, a_stop):
    # The range starts between a_0(q) and b_1(q) and stops between a_1(q) and b_2(q): the zero
    # orbit is neutrally stable at both ends and unstable in the first tongue b_1 < a < a_1,
    # where one multiplier lies beyond -1.
    def f(t, y, a):
        return np.array([y[1], -(a - 2.0 * q * math.cos(2.0 * t)) * y[0]])

    def jac(t, y, a):
        return np.array([[0.0, 1.0], [-(a - 2.0 * q * math.cos(2.0 * t)), 0.0]])

    branch = continue_orbits(f, [0.0, 0.0], a_start, a_stop, period=lambda a: math.pi, jac=jac,
                             ds_max=0.2)
    assert branch.status == "completed"
    assert branch.p[-1] == pytest.approx(a_stop, abs=1e-12)
    assert [b.kind for b in branch.bifurcations] == ["period_doubling", "period_doubling"]
    located = [b.p for b in branch.bifurcations]
    assert located == pytest.approx([mathieu_b(1, q), mathieu_a(1, q)], abs=1e-6)
    for b in branch.bifurcations:
        assert b.located
        assert np.min(np.abs(b.multipliers + 1.0)) < 1e-5
    inside = (branch.p > located[0] + 1e-3) & (branch.p < located[1] - 1e-3)
    assert inside.any() and not branch.stable[inside].any()
    assert branch.stable[~inside & ((branch.p < located[0]) | (branch.p > located[1]))].all()


# --- damped linear oscillator driven by a sine ---------------------------------------------

OMEGA0, ZETA, FORCE = 1.3, 0.08, 0.7  # rad/s, 1, m/s^2


def _oscillator(t, y, omega):
    return np.array([y[1], -2.0 * ZETA * OMEGA0 * y[1] - OMEGA0**2 * y[0]
                     + FORCE * math.sin(omega * t)])


def _oscillator_jac(t, y, omega):
    return np.array([[0.0, 1.0], [-OMEGA0**2, -2.0 * ZETA * OMEGA0]])


def test_linear_oscillator_multipliers_and_orbit_are_analytic():
    branch = continue_orbits(_oscillator, [0.0, 0.0], 0.6, 2.0, period=lambda w: 2 * math.pi / w,
                             jac=_oscillator_jac, rtol=1e-10, atol=1e-12, ds_max=0.35)
    assert branch.status == "completed"
    assert branch.p.size > 10 and branch.stable.all() and not branch.bifurcations
    lam = -ZETA * OMEGA0 + 1j * OMEGA0 * math.sqrt(1.0 - ZETA**2)
    for omega, y, mu in zip(branch.p, branch.y, branch.multipliers, strict=True):
        T = 2.0 * math.pi / omega
        expected = np.exp(np.array([lam, np.conj(lam)]) * T)
        got = mu[np.argsort(-mu.imag)]
        assert np.abs(got - expected[np.argsort(-expected.imag)]).max() < 1e-8
        # steady state x = Im(F H e^{i omega t}), H = 1 / (omega0^2 - omega^2 + 2 i zeta
        # omega0 omega), at t = 0
        H = FORCE / (OMEGA0**2 - omega**2 + 2j * ZETA * OMEGA0 * omega)
        assert np.abs(y - np.array([H.imag, (1j * omega * H).imag])).max() < 1e-8


# --- Duffing: x'' + 0.1 x' + x + x^3 = 0.5 cos(omega t) -------------------------------------


def _duffing(t, y, omega):
    return np.array([y[1], -0.1 * y[1] - y[0] - y[0] ** 3 + 0.5 * math.cos(omega * t)])


def _duffing_jac(t, y, omega):
    return np.array([[0.0, 1.0], [-1.0 - 3.0 * y[0] ** 2, -0.1]])


def _brute_force_amplitudes(omegas: np.ndarray, periods: int) -> np.ndarray:
    """Stroboscopic amplitude sqrt(x^2 + (x'/omega)^2) after ``periods`` forcing periods at
    each omega, each run starting from the previous one's end state (a quasi-static sweep)."""
    y = np.zeros(2)
    amplitudes = []
    for omega in omegas:
        T = 2.0 * math.pi / omega
        sol = solve_ivp(lambda t, z, w=omega: _duffing(t, z, w), (0.0, periods * T), y,
                        method="RK45", rtol=1e-6, atol=1e-8)
        y = sol.y[:, -1]
        amplitudes.append(math.hypot(y[0], y[1] / omega))
    return np.array(amplitudes)


def test_duffing_folds_bound_the_hysteresis_of_brute_force_sweeps():
    branch = continue_orbits(_duffing, [0.0, 0.0], 2.6, 1.2, period=lambda w: 2 * math.pi / w,
                             jac=_duffing_jac, rtol=1e-9, atol=1e-11, ds_max=0.2)
    assert branch.status == "completed"
    folds = sorted(b.p for b in branch.bifurcations if b.kind == "fold")
    assert len(folds) == 2 and all(b.kind == "fold" for b in branch.bifurcations)
    lower_fold, upper_fold = folds
    for b in branch.bifurcations:
        assert b.located and np.min(np.abs(b.multipliers - 1.0)) < 1e-6
    step = 0.05
    omegas = np.round(np.arange(1.2, 2.6 + step / 2, step), 10)
    up = _brute_force_amplitudes(omegas, 30)
    down = _brute_force_amplitudes(omegas[::-1], 30)[::-1]
    # in omega order both jumps are drops: the upward sweep falls off the resonant branch, the
    # downward one climbs onto it
    jump_down = int(np.argmin(np.diff(up)))
    jump_up = int(np.argmin(np.diff(down)))
    assert omegas[jump_down] - step <= upper_fold <= omegas[jump_down + 1] + step
    assert omegas[jump_up] - step <= lower_fold <= omegas[jump_up + 1] + step
    # between the folds the branch has three orbits, the middle one unstable
    between = (branch.p > lower_fold + 0.02) & (branch.p < upper_fold - 0.02)
    assert (~branch.stable[between]).sum() > 0 and branch.stable[between].sum() > 0


# --- the core on a map: logistic y -> p y (1 - y) -----------------------------------------


def _logistic(y: np.ndarray, p: float) -> MapValue:
    return MapValue(p * y * (1.0 - y), np.array([[p * (1.0 - 2.0 * y[0])]]), y * (1.0 - y))


def test_period_doubling_branch_switching_onto_the_closed_form_period_two_orbit():
    branch = continue_branch(_logistic, np.array([0.6]), 2.5, 3.3)
    assert branch.status == "completed"
    (pd,) = branch.bifurcations
    assert pd.kind == "period_doubling" and pd.p == pytest.approx(3.0, abs=1e-8)
    doubled = switch_period_doubling(_logistic, pd, 3.5)
    assert doubled.status == "completed" and doubled.period == 2
    p, y = doubled.p, doubled.y[:, 0]
    roots = [((p + 1) + s * np.sqrt((p - 3) * (p + 1))) / (2 * p) for s in (1.0, -1.0)]
    error = np.minimum(abs(y - roots[0]), abs(y - roots[1]))
    # next to the pitchfork the period-2 equation is nearly singular: error ~ tol / (1 - mu^2)
    assert error[p > 3.01].max() < 1e-8 and error.max() < 1e-5
    # the period-2 orbit doubles again at p = 1 + sqrt(6)
    kinds = [(b.kind, b.period) for b in doubled.bifurcations]
    assert kinds == [("period_doubling", 2)]
    assert doubled.bifurcations[0].p == pytest.approx(1.0 + math.sqrt(6.0), abs=1e-8)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 4), st.integers(0, 2**31 - 1))
def test_iterated_map_derivatives_follow_the_chain_rule(k, seed):
    rng = np.random.default_rng(seed)
    A = 0.5 * rng.standard_normal((3, 3))
    b = rng.standard_normal(3)

    def smooth(y, p):  # y -> tanh(A y) + p b, with its exact derivatives
        z = np.tanh(A @ y)
        return MapValue(z + p * b, (1 - z**2)[:, None] * A, b.copy())

    period_k = IteratedMap(smooth, k)
    y, p, h = rng.standard_normal(3), float(rng.uniform(-1, 1)), 1e-6
    value = period_k(y, p)
    fd_y = np.array([(period_k(y + h * e, p).state - period_k(y - h * e, p).state) / (2 * h)
                     for e in np.eye(3)]).T
    fd_p = (period_k(y, p + h).state - period_k(y, p - h).state) / (2 * h)
    assert np.abs(value.monodromy - fd_y).max() < 1e-8
    assert np.abs(value.parameter_derivative - fd_p).max() < 1e-8


def test_failures_are_statuses():
    def broken(y, p):
        raise PeriodMapError("integration failed")

    assert solve_orbit(broken, np.zeros(1), 0.0).status is NewtonStatus.MAP_FAILED
    branch = continue_branch(broken, np.zeros(1), 0.0, 1.0)
    assert branch.status == "initial_orbit_failed" and branch.p.size == 0
    # no real fixed point: y -> y^2 + 1 + p
    def no_orbit(y, p):
        return MapValue(y**2 + 1.0 + p, np.array([[2.0 * y[0]]]), np.ones(1))

    result = solve_orbit(no_orbit, np.zeros(1), 0.0, max_iter=30)
    assert not result.converged
    assert result.status in (NewtonStatus.MAX_ITERATIONS, NewtonStatus.DIVERGED)


# --- the rig on the reference --------------------------------------------------------------


def test_rig_monodromy_equals_finite_differences_of_the_period_map():
    from pendulab.analysis.continuation.rig_map import RigPeriodMap
    from pendulab.backend import initial_vector
    from pendulab.scenario import load_scenario

    sc = load_scenario("fig09_bifurcation:quick")
    period_map = RigPeriodMap(sc, "excitation.omega", rtol=1e-11, atol=1e-11)
    y = initial_vector(sc, None)
    value = period_map(y, 8.168)
    h = 1e-5
    columns = [(period_map.state_map(y + h * e, 8.168) - period_map.state_map(y - h * e, 8.168))
               / (2 * h) for e in np.eye(8)]
    fd = np.array(columns).T
    assert np.abs(value.monodromy - fd).max() < 1e-5 * (1 + np.abs(fd).max())
    # the two runs take different steps (the tangents join the step control): they agree to
    # the global error of rtol 1e-11 over one period from this far-from-orbit start
    assert np.abs(value.state - period_map.state_map(y, 8.168)).max() < 1e-7


def test_continuation_cli_writes_the_branch_and_its_neimark_sacker_point(tmp_path):
    import json

    import xarray as xr

    from pendulab.cli import main

    out = tmp_path / "c"
    # a brute-force diagram to draw underneath, in the layout `pendulab sweep` writes
    diagram = tmp_path / "orbit_diagram.nc"
    omegas = np.linspace(8.19, 8.21, 5)
    xr.Dataset({"l1": (("point", "sample"), np.full((5, 3), 0.6))},
               coords={"excitation.omega": ("point", omegas)}).to_netcdf(diagram,
                                                                         engine="h5netcdf")
    args = ["--no-progress", "continuation", "fig09_bifurcation:quick", "--param",
            "excitation.omega", "--range", "8.19:8.21", "--diagram", str(diagram), "-o",
            str(out)]
    assert main(args) == 0
    ds = xr.load_dataset(out / "branch.nc", engine="h5netcdf")
    for name in ("param", "l1", "phi2_dot", "multiplier_real", "multiplier_imag", "stable"):
        assert {"long_name", "units"} <= set(ds[name].attrs)
    p = ds["param"].values
    assert np.all(np.diff(p) > 0) and p[0] == pytest.approx(8.19) and p[-1] == pytest.approx(8.21)
    bifurcations = json.loads((out / "bifurcations.json").read_text())
    ns = [b for b in bifurcations if b["kind"] == "neimark_sacker"]
    assert ns, bifurcations
    first = ns[0]
    mu = np.array([complex(*m) for m in first["multipliers"]])
    assert abs(abs(mu[0]) - 1.0) < 1e-6 and abs(mu[0].imag) > 1e-3
    stable = ds["stable"].values.astype(bool)
    assert stable[p < first["param"] - 1e-4].all() and not stable[p > first["param"]][0]
    assert (out / "continuation.png").stat().st_size > 0


@pytest.mark.parametrize(("flag", "value"), [("--range", "8.2"), ("--backend", "nope"),
                                             ("--param", "excitation.nope"),
                                             ("--workers", "0")])
def test_continuation_cli_user_errors_exit_2(tmp_path, flag, value):
    from pendulab.cli import main

    args = {"--range": "8.19:8.21", "--backend": "reference", "--param": "excitation.omega"}
    args[flag] = value
    argv = ["--no-progress", "continuation", "fig09_bifurcation:quick", "-o",
            str(tmp_path / "c")] + [x for kv in args.items() for x in kv]
    assert main(argv) == 2
    assert not (tmp_path / "c").exists()


@pytest.mark.slow
def test_fig09_loss_of_stability_separates_a_point_from_a_closed_curve():
    from pendulab.analysis.continuation.rig import continue_rig
    from pendulab.analysis.stroboscopic import stroboscopic_map
    from pendulab.scenario import load_scenario

    sc = load_scenario("fig09_bifurcation")
    run = continue_rig(sc, "excitation.omega", 8.19, 8.21)
    first = next(b for b in run.branch.bifurcations if b.kind == "neimark_sacker")
    spreads, offsets = [], []
    for omega in (first.p - 1e-3, first.p + 1e-3):
        j = int(np.argmin(np.abs(run.branch.p - omega)))
        orbit = stroboscopic_map(sc.replace(**{"excitation.omega": omega}), periods=8000,
                                 record_from=6000, y0=run.branch.y[j] + 1e-4, rtol=1e-9,
                                 atol=1e-9)
        assert orbit.completed
        l1 = orbit.y[:, 0]
        spreads.append(l1.max() - l1.min())
        offsets.append(abs(l1.mean() - run.branch.y[j, 0]))
    # before: the brute-force points sit on the continued orbit; after: a closed curve
    assert spreads[0] < 1e-3 and offsets[0] < 1e-4
    assert spreads[1] > 1e-2


def test_fig09_bifurcations_stated_in_the_readme():
    """The README's Fig. 9 row: over omega = 8.0 ... 8.3 the period-1 orbit is born in a fold at
    8.00531, loses stability in a Neimark-Sacker bifurcation at 8.20337 rad/s with the
    multipliers 0.9071 +- 0.4209i, is stable again from 8.21943 and loses it at 8.24292."""
    from pendulab.analysis.continuation.rig import continue_rig
    from pendulab.scenario import load_scenario

    run = continue_rig(load_scenario("fig09_bifurcation"), "excitation.omega", 8.0, 8.3)
    found = sorted((b.p, b.kind) for b in run.branch.bifurcations)
    folds = [p for p, k in found if k == "fold"]
    ns = [p for p, k in found if k == "neimark_sacker"]
    assert folds and folds[0] == pytest.approx(8.00531, abs=1e-5)
    assert ns[:3] == pytest.approx([8.20337, 8.21943, 8.24292], abs=1e-5)
    first = next(b for b in run.branch.bifurcations if b.kind == "neimark_sacker"
                 and abs(b.p - 8.20337) < 1e-4)
    pair = sorted(first.multipliers, key=lambda m: -abs(m))[0]
    assert abs(pair) == pytest.approx(1.0, abs=1e-6)
    assert (abs(pair.real), abs(pair.imag)) == pytest.approx((0.9071, 0.4209), abs=1e-4)
