"""An engine's branch corrected along the reference's (engine_branch), the batches of
one-period runs behind its finite-difference monodromies (engine_runs), and resuming it."""

from __future__ import annotations

import numpy as np
import pytest

from pendulab.analysis.continuation.arclength import Branch

KEY = "excitation.omega"
COARSE = {"backends.mujoco.timestep": 1e-3}  # 10x cheaper runs: plumbing, not accuracy


def _branch(p: np.ndarray, tests: np.ndarray, stable: np.ndarray) -> Branch:
    m = p.size
    y = np.zeros((m, 8))
    return Branch(p, y, np.zeros((m, 8), complex), stable, tests, [], "completed", 1, "",
                  np.zeros((m, 9)))


def test_tracked_indices_space_the_orbits_and_keep_every_event_bracket():
    from pendulab.analysis.continuation.engine_branch import tracked_indices

    p = np.linspace(0.0, 1.0, 101)  # arclength 0.01 per step
    tests = np.ones((101, 3))
    tests[60:, 2] = -1.0  # an event between orbits 59 and 60
    stable = np.arange(101) < 80  # and a loss of stability between 79 and 80
    picks = tracked_indices(_branch(p, tests, stable), spacing=0.1)
    assert picks[0] == 0 and picks[-1] == 100 and picks == sorted(set(picks))
    assert {58, 59, 60, 61} <= set(picks) and {78, 79, 80, 81} <= set(picks)
    gaps = np.diff(p[picks])
    assert gaps.max() <= 0.1 + 1e-9
    # away from the events one orbit in ten
    assert len(picks) <= 11 + 8


def test_process_runs_equal_serial_runs_bit_for_bit():
    pytest.importorskip("mujoco")
    from pendulab.analysis.continuation.engine_map import EnginePeriodMap
    from pendulab.analysis.continuation.engine_runs import ProcessRuns
    from pendulab.scenario import load_scenario

    sc = load_scenario("fig09_bifurcation:quick").replace(**COARSE)
    y = np.array([0.3, 0.2, 0.1, -0.2, 0.0, 0.1, 0.3, -0.1])
    serial = EnginePeriodMap(sc, KEY, "mujoco")
    want = serial(y, 8.2)
    with ProcessRuns(sc, "mujoco", KEY, workers=2) as runner:
        pooled = EnginePeriodMap(sc, KEY, "mujoco", runner=runner)
        got = pooled(y, 8.2)
        assert runner.worker_cpu_s > 0.0
    assert serial.n_runs == pooled.n_runs == 10
    np.testing.assert_array_equal(got.state, want.state)
    np.testing.assert_array_equal(got.monodromy, want.monodromy)
    np.testing.assert_array_equal(got.parameter_derivative, want.parameter_derivative)
    # a state-only run at the same point is kept: the next monodromy runs 8 columns only
    serial.state_map(y, 8.2)
    again = serial.n_runs
    _, M = serial.monodromy(y, 8.2)
    assert serial.n_runs - again == 8
    np.testing.assert_array_equal(M, want.monodromy)


@pytest.mark.slow
def test_tracked_engine_branch_locates_its_own_neimark_sacker_point():
    # MuJoCo at 1 ms (cheap runs): the branch follows the reference's over 8.2 ... 8.206
    # and puts the loss of stability where this engine has it (8.2019), near the
    # reference's 8.20337
    pytest.importorskip("mujoco")
    from pendulab.analysis.continuation.rig import continue_rig
    from pendulab.scenario import load_scenario

    sc = load_scenario("fig09_bifurcation:quick").replace(**COARSE)
    ref = continue_rig(sc, KEY, 8.2, 8.206)
    run = continue_rig(sc, KEY, 8.2, 8.206, backend="mujoco")
    b = run.branch
    assert b.status == "completed" and b.p[0] == 8.2 and b.p[-1] == 8.206
    assert b.p.size < ref.branch.p.size + 1 and run.n_rhs < 400
    ns_ref = [x.p for x in ref.branch.bifurcations if x.kind == "neimark_sacker"]
    ns = [x for x in b.bifurcations if x.kind == "neimark_sacker"]
    # (at 1 ms a second pair crosses before 8.206: the reference's second is at 8.2194)
    assert len(ns_ref) == 1 and ns and ns[0].located
    # 1 ms moves it by ~1.5e-3 rad/s (the gate's coarse case); its pair sits on |mu| = 1
    assert 5e-4 < abs(ns[0].p - ns_ref[0]) < 5e-3
    assert abs(abs(ns[0].multipliers[0]) - 1.0) < 1e-4
    assert b.stable[0] and not b.stable.all()
    # the engine's own orbits: at 1 ms 0.03 (state norm) off the reference's at 8.2
    assert 1e-3 < np.linalg.norm(b.y[0] - ref.branch.y[0]) < 0.1


def test_tracked_engine_branch_resumes_without_recomputing(tmp_path):
    pytest.importorskip("mujoco")
    from pendulab.analysis.continuation.rig import continue_rig
    from pendulab.analysis.continuation.store import BranchStore
    from pendulab.scenario import load_scenario

    sc = load_scenario("fig09_bifurcation:quick").replace(**COARSE)
    request = {"scenario_hash": sc.hash, "backend": "mujoco", "param": KEY}
    whole = continue_rig(sc, KEY, 8.1, 8.11, backend="mujoco")

    class Killed(Exception):
        pass

    seen = []

    def kill_after_two(p: float) -> None:
        seen.append(p)
        if len(seen) == 2:
            raise Killed

    with pytest.raises(Killed):
        continue_rig(sc, KEY, 8.1, 8.11, backend="mujoco", on_point=kill_after_two,
                     store=BranchStore(tmp_path, request, resume=False))
    store = BranchStore(tmp_path, request, resume=True)
    got = continue_rig(sc, KEY, 8.1, 8.11, backend="mujoco", store=store)
    assert whole.branch.p.size >= 4 and whole.branch.status == "completed"
    assert got.resumed == 2 and store.written == whole.branch.p.size - 2
    assert got.n_rhs < whole.n_rhs
    for name in ("p", "y", "multipliers", "stable", "tests"):
        np.testing.assert_array_equal(getattr(got.branch, name), getattr(whole.branch, name))
    assert [(x.kind, x.p) for x in got.branch.bifurcations] == \
        [(x.kind, x.p) for x in whole.branch.bifurcations]


@pytest.mark.slow
def test_mujoco_branch_at_accurate_options_puts_the_loss_of_stability_next_to_the_reference():
    # the README's MuJoCo number: the whole-branch benchmark (benchmarks/continuation_speed.py
    # --engines mujoco) locates it at 8.203526 rad/s; this is the same tracked branch over
    # 8.2 ... 8.206 only
    pytest.importorskip("mujoco")
    from pendulab.analysis.continuation.rig import continue_rig
    from pendulab.scenario import load_scenario
    from pendulab.validation.settings import validation_overrides

    sc = load_scenario("fig09_bifurcation").replace(**validation_overrides("mujoco"))
    run = continue_rig(sc, KEY, 8.2, 8.206, backend="mujoco")
    ns = [x for x in run.branch.bifurcations if x.kind == "neimark_sacker"]
    assert run.branch.status == "completed" and len(ns) == 1 and ns[0].located
    assert abs(ns[0].p - 8.203526) < 2e-5  # reference 8.203371
    assert abs(abs(ns[0].multipliers[0]) - 1.0) < 1e-5
    assert run.n_rhs < 300
