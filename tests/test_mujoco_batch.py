"""MuJoCo batch runs: each equals the backend's own run to the bit, on threads."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pendulab

pytest.importorskip("mujoco")

from pendulab.backends.mujoco.batch_runs import run_batch  # noqa: E402


def _simulated(sc, y0, t0, duration):
    tr = pendulab.simulate(sc, backend="mujoco", t_eval=[t0, t0 + duration], initial_state=y0)
    return np.array([tr[v].values[-1] for v in ("l1", "l2", "phi1", "phi2", "l1_dot", "l2_dot",
                                                 "phi1_dot", "phi2_dot")])


def test_batch_equals_simulate_bit_for_bit():
    # Fig. 9 rig with friction (the native callback on two threads), a tenth of a period
    sc = pendulab.load_scenario("fig09_bifurcation")
    y = np.array(sc.initial_state(), float)
    states = np.array([y + 1e-4 * k * np.eye(8)[k % 8] for k in range(4)])
    duration = 0.1 * 2.0 * math.pi / sc.excitation.omega
    got = run_batch(sc, states, 0.3, duration, nthread=2)
    assert got.completed.all()
    for row, end in zip(states, got.states):
        assert np.array_equal(end, _simulated(sc, row, 0.3, duration))


def test_batch_reports_a_bound_per_run():
    sc = pendulab.load_scenario("fig09_bifurcation")
    y = np.array(sc.initial_state(), float)
    low = y.copy()
    low[0] = sc.rig.l1_min + 1e-4
    low[4] = -1.0  # m1 runs into the moving pulley
    got = run_batch(sc, np.array([y, low]), 0.0, 0.05, nthread=2)
    assert got.status == ("completed", "l1_lower_bound")
    assert np.isnan(got.states[1]).all() and np.isfinite(got.states[0]).all()
