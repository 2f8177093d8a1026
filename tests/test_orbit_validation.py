"""Engine orbit diagrams against the reference's (validation/bifurcation.py): continuation
with carried state, the reference's starts, verdicts, presets, stores and resume, and the
gate on the orbit metrics (which must be able to fail)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pendulab
from pendulab.cli import main
from pendulab.validation import baselines as B
from pendulab.validation.bifurcation import (
    PASSES,
    OrbitDiagram,
    compare_orbit_diagrams,
    run_comparison,
)
from pendulab.validation.orbit_presets import (
    CI,
    FULL,
    PERIOD_ONE_RANGE,
    STANDARD,
    OrbitSettings,
    PresetError,
    preset_named,
)
from pendulab.validation.orbit_verdict import (
    AGREE,
    AGREE_DISTANCE,
    CHAOTIC_BOTH,
    DISAGREE,
    omega_verdict,
    pass_verdict,
)

# reference-only requests: the reference as the "engine" at looser tolerances (cheap)
SMALL = OrbitSettings(8.05, 8.65, 4, 10, 4, settle=50, chunk=2)
LOOSE = {"simulation.rtol": 1e-6, "simulation.atol": 1e-6}


@pytest.fixture(scope="module")
def truth():
    return pendulab.load_scenario("engine_agreement")


def _loose(truth):
    return [("reference", truth.replace(**LOOSE))]


# ------------------------------------------------------------------------------ presets


def test_presets_are_what_the_issue_asks():
    lo, hi = PERIOD_ONE_RANGE
    assert lo <= CI.omega_start < CI.omega_stop == hi and CI.num >= 2
    assert STANDARD.num >= 60 and STANDARD.periods >= 300
    assert (STANDARD.omega_start, STANDARD.omega_stop) == (7.9, 8.996)
    assert FULL.num == 250 and FULL.periods == 8000 and 0 < FULL.chunk < FULL.num
    assert preset_named("standard") is STANDARD
    with pytest.raises(PresetError, match="'nosuch'.*ci, standard, full"):
        preset_named("nosuch")


def test_an_unknown_preset_exits_2_before_any_work(capsys):
    assert main(["--no-progress", "validate", "orbit:engine_agreement", "--backends",
                 "reference", "--preset", "huge"]) == 2
    assert "--preset: 'huge'" in capsys.readouterr().err


# ------------------------------------------------------------------------------ verdicts


def test_pass_verdicts():
    l1 = np.linspace(0.4, 0.6, 50)
    assert pass_verdict(1, 1, 0.5 * AGREE_DISTANCE, l1, l1) == AGREE
    assert pass_verdict(1, 1, 2 * AGREE_DISTANCE, l1, l1) == DISAGREE  # another orbit
    assert pass_verdict(1, 2, 0.0, l1, l1) == DISAGREE
    assert pass_verdict(0, 1, 0.0, l1, l1) == DISAGREE
    assert pass_verdict(-1, -1, np.nan, None, None) == AGREE  # the same bound on both sides
    assert pass_verdict(-1, 1, np.nan, None, l1) == DISAGREE
    # chaotic on both sides: the l1 statistics decide (10 % of the range: 0.02 m here)
    assert pass_verdict(0, 0, 0.1, l1, l1[::-1] + 0.01) == CHAOTIC_BOTH
    assert pass_verdict(0, 0, 0.1, l1, l1 + 0.05) == DISAGREE  # mean off
    assert pass_verdict(0, 0, 0.1, l1, 0.5 + 2 * (l1 - 0.5)) == DISAGREE  # range off
    assert omega_verdict([AGREE, CHAOTIC_BOTH]) == CHAOTIC_BOTH
    assert omega_verdict([CHAOTIC_BOTH, DISAGREE]) == DISAGREE
    assert omega_verdict([AGREE, AGREE]) == AGREE


def _diagram(name, periods, points, l1):
    om = np.array([8.0, 8.1, 8.2])
    return OrbitDiagram(name, om, points, l1, np.array(periods), [["completed"] * 3] * 2,
                        np.zeros((2, 3, 8)), 0.0)


def test_comparison_counts_and_verdicts_per_pass_and_omega():
    p = np.zeros((4, 4))
    l1 = np.zeros(4)
    ref = _diagram("reference", [[1, 1, -1], [1, 1, 1]], [[p, p, None], [p, p, p]],
                   [[l1, l1, None], [l1, l1, l1]])
    eng = _diagram("x", [[1, -1, -1], [1, 2, 1]], [[p + 1e-4, None, None], [p, p, p]],
                   [[l1, None, None], [l1, l1, l1]])
    oc = compare_orbit_diagrams(ref, eng)
    assert oc.verdicts.tolist() == [[AGREE, DISAGREE, AGREE], [AGREE, DISAGREE, AGREE]]
    assert oc.omega_verdicts.tolist() == [AGREE, DISAGREE, AGREE]
    np.testing.assert_array_equal(oc.disagreeing_omegas(), [8.1])
    m = oc.metrics()
    assert m["orbit_gap_mismatch"] == 1 and m["orbit_period_mismatch"] == 1
    assert m["orbit_disagree"] == 1
    assert m["orbit_distance_median"] == 0.0
    assert m["orbit_distance_max"] == pytest.approx(2e-4)
    assert m["orbit_period_one_missing"] == pytest.approx(3 / 6)


# --------------------------------------------------------------- continuation and starts


def test_engine_chains_start_where_the_reference_started_that_omega(truth):
    ref, (eng,), _ = run_comparison(truth, _loose(truth), SMALL, workers=2)
    assert ref.backend == "reference" and eng.backend == "reference"
    n = SMALL.num
    for k, p in enumerate(PASSES):
        order = list(range(n)) if p == "up" else list(range(n))[::-1]
        # the reference's pass is one chain: each omega starts where the last one ended (a
        # gap hands on the state it started from)
        for a, b in zip(order, order[1:]):
            moved = not np.array_equal(ref.start_states[k, a], ref.start_states[k, b])
            assert moved == (ref.periods[k, a] >= 0)
        # each engine chain of SMALL.chunk omegas starts from the reference's state there
        for j0 in range(0, n, SMALL.chunk):
            i = order[j0]
            np.testing.assert_array_equal(eng.start_states[k, i], ref.start_states[k, i])
        # inside a chain the engine carries its own state
        i1 = order[1]
        assert eng.periods[k, order[0]] >= 0
        assert not np.array_equal(eng.start_states[k, i1], ref.start_states[k, i1])
    oc = compare_orbit_diagrams(ref, eng, "engine_agreement", SMALL)
    assert oc.verdicts.shape == (2, n) and 0.0 < oc.metrics()["orbit_distance_median"] < 0.1


def test_an_engine_chain_restarts_from_the_reference_after_a_gap(truth):
    # the "engine" (the reference, loose) has its top pulley lower (Ln 1.85 m): it ends on the
    # upper bound at 8.65, the first omega of the down pass's first chain; the chain's next
    # omega starts from the reference's state there, not from the gap's start state
    eng_sc = truth.replace(**LOOSE, **{"rig.Ln": 1.85})
    ref, (eng,), _ = run_comparison(truth, [("reference", eng_sc)], SMALL, workers=1)
    down, top, next_down = PASSES.index("down"), SMALL.num - 1, SMALL.num - 2
    assert eng.statuses[down][top] == "l1_upper_bound" and eng.periods[down, top] == -1
    assert not np.array_equal(ref.start_states[down, top], ref.start_states[down, next_down])
    np.testing.assert_array_equal(eng.start_states[down, next_down],
                                  ref.start_states[down, next_down])
    assert eng.statuses[down][next_down] == "completed"


def _point_files(store_root) -> dict[str, tuple[int, int]]:
    return {str(p): (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in Path(store_root).rglob("points/*.npz")}


def assert_same_diagram(a: OrbitDiagram, b: OrbitDiagram) -> None:
    np.testing.assert_array_equal(a.periods, b.periods)
    assert a.statuses == b.statuses
    for ra, rb in zip(a.points, b.points, strict=True):
        for pa, pb in zip(ra, rb, strict=True):
            assert (pa is None) == (pb is None)
            if pa is not None:
                assert pa.tobytes() == pb.tobytes()


def test_a_resumed_comparison_recomputes_no_finished_omega(tmp_path, truth):
    ref, (first,), _ = run_comparison(truth, _loose(truth), SMALL, workers=2,
                                      store_root=tmp_path)
    assert first.n_stored == 0
    files = _point_files(tmp_path)
    assert len(files) == 2 * (2 * SMALL.num)  # the reference's and the engine's points
    _, (again,), _ = run_comparison(truth, _loose(truth), SMALL, workers=2,
                                    store_root=tmp_path, resume=True)
    assert again.n_stored == 2 * SMALL.num and _point_files(tmp_path) == files
    assert_same_diagram(again, first)
    # an interrupted run: only the lost points are computed
    lost = sorted(f for f in files if "-engines-" in f)[-2:]
    for f in lost:
        Path(f).unlink()
    _, (partial,), _ = run_comparison(truth, _loose(truth), SMALL, workers=1,
                                      store_root=tmp_path, resume=True)
    assert partial.n_stored == 2 * SMALL.num - len(lost)
    kept = {k: v for k, v in files.items() if k not in lost}
    assert {k: v for k, v in _point_files(tmp_path).items() if k not in lost} == kept
    assert_same_diagram(partial, first)
    # without resume the stored points are recomputed (validation measures today's code)
    _, (fresh,), _ = run_comparison(truth, _loose(truth), SMALL, workers=1,
                                    store_root=tmp_path)
    assert fresh.n_stored == 0
    assert_same_diagram(fresh, first)


def _orbit_rows(printed: str) -> list[str]:
    """The orbit rows of the validate table without their wall times."""
    return [ln.split(", wall")[0] for ln in printed.splitlines() if ln.startswith("orbit ")]


def test_validate_cli_resumes_the_orbit_entry(tmp_path, capsys):
    args = ["--no-progress", "validate", "orbit:engine_agreement", "--backends", "reference",
            "--preset", "smoke", "--set", "simulation.rtol=1e-6", "--store", str(tmp_path),
            "--workers", "2"]
    assert main(args) == 0
    first = capsys.readouterr().out
    files = _point_files(tmp_path)
    assert len(files) == 2 * 4 and "from the store" not in first
    assert main([*args, "--resume"]) == 0
    again = capsys.readouterr().out
    assert "4 of 4 points from the store (reference)" in again
    assert _point_files(tmp_path) == files
    assert _orbit_rows(again) == _orbit_rows(first)


# ------------------------------------------------------------------------------ the gate


def _ci_check(*extra: str) -> list[str]:
    return ["--no-progress", "validate", "orbit:engine_agreement", "--backends", "mujoco",
            "--check", *extra]


def _orbit_regressions(out: str) -> set[str]:
    rows = out.split("REGRESSED:", 1)[1].splitlines()[2:] if "REGRESSED:" in out else []
    return {r.split()[2] for r in rows if r.strip() and "orbit:" in r}


@pytest.mark.slow
def test_the_ci_preset_finds_period_one_on_both_sides_for_every_engine(capsys):
    """``pendulab validate --check`` runs this entry for all engines; here its claim."""
    assert main(["--no-progress", "validate", "orbit:engine_agreement", "--check"]) == 0
    out = capsys.readouterr().out
    rows = [ln for ln in out.splitlines() if ln.startswith("orbit ")]
    assert len(rows) == 4  # the reference itself and the three engines
    for row in rows:
        assert "without period 1 over 8.0-8.2 0;" in row, row
        assert "disagree 0;" in row, row


def test_a_coarse_mujoco_timestep_fails_the_gate_on_the_orbit_metrics(capsys):
    assert "orbit:engine_agreement" in B.load_baselines().get("mujoco", {})
    assert main(_ci_check("--set", "backends.mujoco.timestep=1e-3")) == 1
    out = capsys.readouterr().out
    regressed = _orbit_regressions(out)
    assert "orbit_distance_median" in regressed, out
