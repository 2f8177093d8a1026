"""The validation suite: metrics, refinement order, horizons, orbit-diagram agreement,
baselines and the regression gate (which must be able to fail)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pendulab
from pendulab.cli import main
from pendulab.validation import baselines as B
from pendulab.validation.convergence import observed_order, refinement_knob
from pendulab.validation.horizon import comparison_horizon
from pendulab.validation.metrics import compare
from pendulab.validation.suite import resolve_backends, split_overrides

ENGINES = ("mujoco", "exudyn", "pymunk")


def first_engine() -> str | None:
    for name in ENGINES:
        try:
            from pendulab.registry import get_backend

            get_backend(name)
            return name
        except Exception:
            continue
    return None


@pytest.fixture(scope="module")
def quick():
    sc = pendulab.load_scenario("engine_agreement:quick")
    return sc, pendulab.simulate(sc, backend="reference")


# ------------------------------------------------------------------------------- metrics


def test_identical_runs_agree_exactly(quick):
    sc, ref = quick
    m = compare(ref, ref, sc)
    assert m["pos_max"] == 0.0 and m["tension_max"] == 0.0 and m["energy_max"] == 0.0
    assert m["cable_drift"] < 1e-12  # the reference keeps the cable length exactly
    assert m["status_match"] == 1.0 and m["coverage"] == 1.0
    assert m["t_exceed"] == pytest.approx(1.0)


def test_position_error_and_first_exceedance(quick):
    sc, ref = quick
    bad = ref.copy(deep=True)
    late = bad.time.values >= 0.5
    bad["x1"].values[late] += 2e-3
    bad["yM"].values[:] += 1e-4
    m = compare(bad, ref, sc, threshold=1e-3)
    assert m["pos_max"] == pytest.approx(2e-3)
    assert m["pos_max_m1"] == pytest.approx(2e-3)
    assert m["pos_max_M"] == pytest.approx(1e-4)
    assert m["pos_max_m2"] == 0.0
    assert m["t_exceed"] == pytest.approx(0.5)
    only_m = ref.copy(deep=True)
    only_m["yM"].values[:] += 1e-4
    # M moved along its line: the rebuilt cable length is off by the same 1e-4 m
    assert compare(only_m, ref, sc)["cable_drift"] == pytest.approx(1e-4, rel=1e-6)


def test_horizon_cuts_and_nan_is_worst(quick):
    sc, ref = quick
    bad = ref.copy(deep=True)
    bad["x2"].values[bad.time.values > 0.6] = np.nan
    m = compare(bad, ref, sc, horizon=0.5)
    assert m["pos_max"] == 0.0 and math.isinf(m["pos_max_run"])
    assert compare(bad, ref, sc)["pos_max"] == math.inf


def test_early_stop_lowers_coverage(quick):
    sc, ref = quick
    short = ref.isel(time=slice(0, 51)).copy(deep=True)
    short.attrs = {**ref.attrs}
    short.attrs["status"] = "l1_lower_bound"
    m = compare(short, ref, sc)
    assert m["coverage"] == pytest.approx(51 / 101)
    assert m["status_match"] == 0.0


def test_declared_horizon(quick):
    sc, ref = quick
    h = comparison_horizon(sc.replace(**{"simulation.horizon": 0.3}), ref)
    assert h.source == "declared" and h.t_end == pytest.approx(0.3)
    assert comparison_horizon(sc, ref).source == "whole run"


# ------------------------------------------------------------------------------- convergence


def test_observed_order_and_floor():
    h = np.array([8e-4, 4e-4, 2e-4, 1e-4, 5e-5])
    e = 3.0 * h**2
    order, floor, reached = observed_order(h, e)
    assert order == pytest.approx(2.0) and not reached
    e_floor = np.maximum(3.0 * h**2, 1e-7)  # 3 h^2 meets 1e-7 between 2e-4 and 1e-4
    order, floor, reached = observed_order(h, e_floor)
    assert order == pytest.approx(2.0, abs=0.1) and reached and floor == pytest.approx(1e-7)


def test_refinement_knobs():
    assert refinement_knob("reference").key == "simulation.rtol"
    eng = first_engine()
    if eng is None:
        pytest.skip("no engine backend loads yet")
    knob = refinement_knob(eng)
    assert knob is not None and knob.key.startswith(f"backends.{eng}.")
    assert len(knob.values) >= 3 and list(knob.values) == sorted(knob.values, reverse=True)


# ------------------------------------------------------------------------------- orbit
# (the orbit-diagram comparison: tests/test_orbit_validation.py)


def test_validate_refuses_an_unknown_executor_before_any_work(capsys):
    assert main(["--no-progress", "validate", "orbit:engine_agreement", "--backends",
                 "reference", "--executor", "threads"]) == 2
    assert "threads" in capsys.readouterr().err


# ------------------------------------------------------------------------------- baselines


def test_baseline_round_trip_and_check(tmp_path):
    measured = {("reference", "a:quick"): {"pos_max": 1e-6, "t_exceed": 1.0,
                                           "orbit_gap_mismatch": 0.0, "wall_time": 3.0}}
    data = B.update(measured, {"mujoco": {"b": {"pos_max": 1.0}}}, {("reference", "a:quick"): 20})
    p = B.save_baselines(data, tmp_path / "b.toml")
    back = B.load_baselines(p)
    assert back["mujoco"]["b"]["pos_max"] == 1.0  # pairs not measured are kept
    assert back["reference"]["a:quick"] == {"pos_max": 2e-6, "t_exceed": 0.9,
                                            "orbit_gap_mismatch": 2.0}
    assert B.check(measured, back) == []
    regs = B.check({("reference", "a:quick"): {"pos_max": 3e-6, "t_exceed": 0.5,
                                               "orbit_gap_mismatch": 2.0}}, back)
    assert {r.metric for r in regs} == {"pos_max", "t_exceed"}


@pytest.mark.parametrize("baselines", [
    {},                                                          # an empty file
    {"pymunk": {"other": {"pos_max": 1.0}}},                     # an unrelated one
    {"reference": {"a:quick": {"t_exceed": 0.9}}},               # a metric missing
])
def test_a_baselines_file_that_does_not_cover_the_run_is_an_error(baselines):
    measured = {("reference", "a:quick"): {"pos_max": 1e-6, "t_exceed": 1.0}}
    with pytest.raises(B.BaselineError, match="reference / a:quick"):
        B.check(measured, baselines)


def test_a_metric_measured_as_nan_needs_no_threshold_but_regresses_against_one():
    assert B.check({("r", "a"): {"pos_max": float("nan")}}, {"r": {"a": {}}}) == []
    regs = B.check({("r", "a"): {"pos_max": float("nan")}}, {"r": {"a": {"pos_max": 1.0}}})
    assert [r.metric for r in regs] == ["pos_max"]
    assert B.update({("r", "a"): {"pos_max": float("nan")}}, {}) == {"r": {"a": {}}}


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_non_finite_thresholds_are_refused(tmp_path, value):
    p = tmp_path / "b.toml"
    p.write_text(f'[reference."x"]\npos_max = {value}\n')
    with pytest.raises(B.BaselineError, match="pos_max"):
        B.load_baselines(p)


def test_the_gate_refuses_an_empty_baselines_file(tmp_path, capsys):
    from pendulab.cli import main

    empty = tmp_path / "empty.toml"
    empty.write_text("")
    code = main(["--no-progress", "validate", "engine_agreement", "--backends", "mujoco",
                 "--check", "--set", "backends.mujoco.timestep=1e-3", "--baselines", str(empty),
                 "--set", "simulation.t_end=0.05"])
    assert code == 2
    err = capsys.readouterr().err
    assert "no threshold for" in err and "every metric within" not in err


def test_bad_baselines_file_is_a_user_error(tmp_path):
    p = tmp_path / "b.toml"
    p.write_text('[reference."x"]\npos_max = "big"\n')
    with pytest.raises(pendulab.ScenarioError, match="pos_max"):
        B.load_baselines(p)


def test_checked_in_baselines_cover_the_quick_set():
    from pendulab.validation.suite import QUICK_SET

    data = B.load_baselines()
    for entry in QUICK_SET:
        assert entry in data["reference"], entry


# ------------------------------------------------------------------------------- suite


def test_unloadable_backend_is_skipped_with_a_note(monkeypatch):
    import pendulab.registry as R

    real = R.get_backend

    def broken(name):
        if name == "mujoco":
            raise AttributeError("module has no attribute 'MujocoBackend'")
        return real(name)

    monkeypatch.setattr(R, "get_backend", broken)
    ok, skipped = resolve_backends("reference,mujoco")
    assert ok == ["reference"] and "MujocoBackend" in skipped["mujoco"]


def test_unknown_backend_exits_2(capsys):
    assert main(["--no-progress", "validate", "engine_agreement:quick",
                 "--backends", "nosuch"]) == 2
    assert "nosuch" in capsys.readouterr().err


def test_integration_overrides_reach_only_the_runs_under_test():
    phys, test = split_overrides({"simulation.rtol": 1e-3, "backends.mujoco.timestep": 1e-3,
                                  "excitation.omega": 8.1})
    assert phys == {"excitation.omega": 8.1}
    assert set(test) == {"simulation.rtol", "backends.mujoco.timestep"}


# ------------------------------------------------------------------------------- the gate


def test_gate_passes_then_fails_for_a_coarse_reference(tmp_path, capsys):
    base = str(tmp_path / "baselines.toml")
    args = ["--no-progress", "validate", "engine_agreement:quick", "--backends", "reference",
            "--baselines", base]
    assert main([*args, "--update-baselines"]) == 0
    assert main([*args, "--check"]) == 0
    capsys.readouterr()
    assert main([*args, "--check", "--set", "simulation.rtol=1e-3",
                 "--set", "simulation.atol=1e-3"]) == 1
    out = capsys.readouterr().out
    assert "REGRESSED" in out and "pos_max" in out and "reference" in out


def test_gate_fails_for_a_ten_times_larger_engine_timestep(capsys):
    """Against the checked-in baselines: passes as is, fails with a 10x timestep."""
    eng = first_engine()
    if eng is None:
        pytest.skip("no engine backend loads yet")
    if "engine_agreement:quick" not in B.load_baselines().get(eng, {}):
        pytest.fail(f"no checked-in baseline for {eng}: run pendulab validate "
                    "--update-baselines")
    knob = refinement_knob(eng)
    args = ["--no-progress", "validate", "engine_agreement:quick", "--backends", eng]
    assert main([*args, "--check"]) == 0
    capsys.readouterr()
    assert main([*args, "--check", "--set", f"{knob.key}={10 * knob.base!r}"]) == 1
    out = capsys.readouterr().out
    assert "REGRESSED" in out and "pos_max" in out and eng in out
