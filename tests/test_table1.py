"""The twelve Table 1 scenarios: they load, carry the paper's parameters, run their quick
variant on the reference backend and write their plots with ``pendulab run``."""

from __future__ import annotations

import math

import pytest

import pendulab

CASES = [(n, amp, T, "cable" if n <= 6 else "spring", n % 2 == 0)
         for n, (amp, T) in enumerate([(13, 0.65), (13, 0.65), (18, 0.41), (18, 0.41),
                                       (23, 0.40), (23, 0.40)] * 2, start=1)]


@pytest.mark.parametrize("n, amp, period, connection, coils", CASES)
def test_case_parameters(n, amp, period, connection, coils):
    sc = pendulab.load_scenario(f"table1/case{n:02d}")
    assert {"paper", "table1"} <= set(sc.tags)
    assert sc.excitation.f0 == pytest.approx(amp * 1e-3)
    assert 2 * math.pi / sc.excitation.omega == pytest.approx(period)
    assert sc.rig.connection == connection
    assert sc.coils.enabled is coils
    # coils centred where M hangs at t = 0
    yM0 = sc.rig.Ln - sc.rig.s - 0.0 - sc.initial.l1
    assert sc.coils.center == pytest.approx(yM0)
    assert pendulab.load_scenario(f"table1/case{n:02d}:quick").simulation.t_end <= 2.0


@pytest.mark.parametrize("n", [1, 2, 5, 8, 11, 12])
def test_quick_variant_runs_and_writes_plots(n, tmp_path):
    from pendulab.cli import main

    assert main(["run", f"table1/case{n:02d}:quick", "-o", str(tmp_path)]) == 0
    for name in ("time_histories.png", "phase_planes.png", "trajectory.nc"):
        assert (tmp_path / name).stat().st_size > 1000


@pytest.mark.parametrize("n", range(1, 13))
def test_every_quick_case_completes_or_ends_with_a_status(n):
    ds = pendulab.simulate(pendulab.load_scenario(f"table1/case{n:02d}:quick"))
    assert ds.attrs["status"] in ("completed", "l1_lower_bound", "l1_upper_bound")
    if ds.attrs["status"] == "completed":
        assert ds["time"].values[-1] == pytest.approx(2.0)


def test_coils_push_m_up_with_the_qcf_force():
    ds = pendulab.simulate(pendulab.load_scenario("table1/case08:quick"))
    assert ds["F_em"].values[0] == pytest.approx(15.0, rel=0.05)
    off = pendulab.simulate(pendulab.load_scenario("table1/case07:quick"))
    assert abs(off["F_em"].values).max() == 0.0


# the cable-link cases with their rope (rig.link = "unilateral", the default): how long each is
# run (s); both end on the l1 lower bound before that, case VI while its rope is slack
CABLE_LINK_CASES = {4: 3.6, 6: 2.0}


def _cable_link_run(n: int, t_end: float):
    """Case n at rtol 1e-12 on a 2.5e-4 s grid that holds every rope switch and the instant
    after it: (scenario, raw run, trajectory)."""
    import numpy as np
    from test_friction import JUMP_GAP

    from pendulab.backend import initial_vector, output_times
    from pendulab.backends.reference.backend import trajectory_from_raw
    from pendulab.integrator.rig import integrate_rig
    from pendulab.models import kernel as K

    sc = pendulab.load_scenario(f"table1/case{n:02d}", overrides={
        "simulation.t_end": t_end, "simulation.dt_output": 2.5e-4, "simulation.rtol": 1e-12,
        "simulation.atol": 1e-12, "simulation.integrator": "dop853"})
    assert sc.rig.link == "unilateral"
    t, y0 = output_times(sc, None), initial_vector(sc, None)
    raw = integrate_rig(sc, t, y0)
    breaks = raw.events.t[raw.events.kind == K.EV_LINK]
    raw = integrate_rig(sc, np.unique(np.concatenate([t, breaks, breaks + JUMP_GAP])), y0)
    again = raw.events.t[raw.events.kind == K.EV_LINK]
    np.testing.assert_allclose(again, breaks, rtol=0, atol=1e-12)
    return sc, raw, trajectory_from_raw(sc, raw, 0.0)


@pytest.mark.parametrize("n", sorted(CABLE_LINK_CASES))
def test_cable_link_goes_slack_never_pushes_and_loses_energy_only_at_its_jerks(n):
    """Cases IV and VI with the rope: slack phases of the link, its tension >= 0 whenever it is
    taut (the bilateral rod pushed with -1.6 N / -7.3 N), and the energy balance
    E(0) - E + W_in - W_out (slider and solenoid in, friction out) flat between the rope's
    jerks and stepping at each by exactly what the jerk dissipates (models/jerk.py)."""
    import numpy as np
    from test_friction import _slider_power, _work_across_jumps

    from pendulab.models import kernel as K
    from pendulab.models.jerk import (
        JERK_D_FRICTION,
        JERK_D_LINK,
        JERK_LINK,
        JERK_W_SLIDER,
        N_JERK,
        jerk,
    )

    sc, raw, ds = _cable_link_run(n, CABLE_LINK_CASES[n])
    t, slack = ds["time"].values, ds["link_slack"].values
    assert ds.attrs["status"] == "l1_lower_bound"  # m1 reaches its pulley
    assert round(raw.t_final, 2) == {4: 3.13, 6: 1.52}[n]  # case IV's header states 3.13 s
    assert slack.any() and ds.attrs["link_events"] == (4 if n == 4 else 1)
    assert float(ds["link_tension"].values[~slack].min()) > -1e-9
    ev = raw.events.kind == K.EV_LINK
    switches = raw.events.t[ev]
    # the jerks: the rope's events that end a slack phase (the sample at an event time holds
    # the state before it)
    steps = np.zeros(t.size)
    losses = []
    for tb, yb in zip(switches, raw.events.y[ev]):
        i = int(np.searchsorted(t, tb))
        if not raw.modes[i] & K.LINK_SLACK:
            continue
        out = np.zeros(N_JERK)
        jerk(float(tb), np.ascontiguousarray(yb).copy(), raw.p, bool(raw.modes[i] & K.SLACK),
             True, JERK_LINK, out)
        loss = out[JERK_D_FRICTION] + out[JERK_D_LINK] - out[JERK_W_SLIDER]
        losses.append(loss)
        steps[i + 1:] += loss
    assert len(losses) == (2 if n == 4 else 0)
    assert all(loss > 0.0 for loss in losses)  # each jerk takes energy
    if n == 4:  # the README's Table 1 text states them
        assert f"{losses[0]:.2f} {losses[1]:.1e}" == "0.56 2.2e-04"
        assert np.round(switches, 2).tolist() == [1.42, 1.56, 2.96, 3.06]
    else:
        assert np.round(switches, 2).tolist() == [1.4]
    E = ds["energy"].values
    W_in = _work_across_jumps(t, _slider_power(raw) + ds["power_em"].values, switches)
    W_out = _work_across_jumps(t, ds["power_friction"].values, switches)
    lost = E[0] - E + W_in - W_out
    # Simpson on 2.5e-4 s samples of the tanh friction power: 1.3e-6 J (case IV), against
    # steps of 0.56 J and 2.2e-4 J
    assert np.max(np.abs(lost - steps)) < 5e-6


@pytest.mark.parametrize("n, push, seconds, start", [(4, -1.6, 0.10, 1.42),
                                                     (6, -7.3, 0.12, 1.40)])
def test_bilateral_rod_pushes_where_the_rope_goes_slack(n, push, seconds, start):
    """rig.link = "bilateral" keeps the rigid rod: in cases IV and VI it pushes (the README's
    Table 1 text states the minimum tension (N) and how long it stays negative (s))."""
    import numpy as np

    sc = pendulab.load_scenario(f"table1/case{n:02d}", overrides={
        "rig.link": "bilateral", "simulation.t_end": 2.0, "simulation.dt_output": 1e-3,
        "simulation.rtol": 1e-9, "simulation.atol": 1e-9})
    ds = pendulab.simulate(sc)
    T = ds["link_tension"].values
    assert ds.attrs["link_events"] == 0 and not ds["link_slack"].values.any()
    assert round(float(T.min()), 1) == push
    assert round(float(np.sum(T < 0.0)) * 1e-3, 2) == seconds
    assert round(float(ds["time"].values[np.argmax(T < 0.0)]), 2) == start


@pytest.mark.parametrize("n, status, t_final", [(1, "completed", 30.0),
                                                (2, "l1_upper_bound", 3.81),
                                                (3, "completed", 30.0),
                                                (5, "l1_upper_bound", 7.46)])
def test_other_cable_link_cases_keep_their_rope_taut(n, status, t_final):
    """Cases I, II, III and V: the rope never goes slack, so the rod's results stand (the
    README's Table 1 text)."""
    sc = pendulab.load_scenario(f"table1/case{n:02d}", overrides={
        "simulation.rtol": 1e-9, "simulation.atol": 1e-9})
    ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == status and round(ds.attrs["t_final"], 2) == t_final
    assert ds.attrs["link_events"] == 0 and float(ds["link_tension"].min()) > 0.49
