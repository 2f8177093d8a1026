"""Every bad input of issue 18 refused cleanly, runs bounded by a budget, outputs whole or not
at all: exit 2 with one ``error:`` line naming the key, or a finite result with a status."""

from __future__ import annotations

import contextlib
import io
import math
import os
import stat
import sys

import numpy as np
import pytest

import pendulab
from pendulab.cli import main
from pendulab.scenario import ScenarioError, load_scenario


def run_cli(*argv: str) -> tuple[int, list[str]]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["--no-progress", *argv])
    return code, [ln for ln in err.getvalue().splitlines() if ln.strip()]


def refused(argv: list[str], fragment: str) -> str:
    code, lines = run_cli(*argv)
    assert code == 2, lines
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert fragment in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("override, key", [
    ("simulation.max_steps=nan", "'simulation.max_steps'"),
    ("simulation.max_steps=1e30", "'simulation.max_steps'"),
    ("simulation.max_steps=inf", "'simulation.max_steps'"),
    ("sweep.periods=nan", "'sweep.periods'"),
    ("sweep.periods=1e300", "'sweep.periods'"),
    ("sweep.values.num=inf", "'sweep.values.num'"),
    ("sweep.values.num=2.5", "'sweep.values.num'"),
    ("simulation.rtol=10", "'simulation.rtol' = 10.0: must lie in [1e-15, 1)"),
    ("simulation.atol=10", "'simulation.atol' = 10.0: must lie in [1e-15, 1)"),
    ("lyapunov.rtol=1", "'lyapunov.rtol'"),
    ("simulation.dt_output=1e-12", "'simulation.dt_output'"),
    ("simulation.t_end=1e300", "'simulation.t_end'"),
    ("rig.m1=5e-324", "'rig.m1' = 5e-324: makes the run infeasible"),
    ("rig.c=1e30", "'rig.c' = 1e+30: makes the run infeasible"),
    ("rig.k=1e30", "'rig.k'"),
    ("backends.mujoko.timestep=0.001", "'backends.mujoko.timestep' = 0.001: unknown engine"),
    ("base='other.toml'", "'base'"),
    ("variants.quick.rig.M=2", "'variants.quick.rig.M'"),
    ("source='x.toml'", "'source'"),
    ("variant='quick'", "'variant'"),
    ('name="a\\u0000b"', "'name'"),
    ("coils.current=nan", "'coils.current'"),
    ("initial.phi2=1e308", "'initial.phi2'"),
    ("rig.Ln=1e300", "'rig.Ln'"),
])
def test_bad_scenario_values_are_refused_naming_the_key(override, key):
    refused(["show", "conservative", "--set", override], key)


def test_a_forcing_too_fast_to_resolve_is_refused():
    refused(["show", "conservative", "--set", "excitation.kind='sine'", "--set",
             "excitation.omega=1e30"], "'excitation.omega' = 1e+30: makes the run infeasible")


def test_lugre_bristles_too_stiff_to_resolve_are_refused():
    refused(["show", "conservative", "--set", "friction.model='lugre'", "--set",
             "friction.mu=[0.01, 0.01]", "--set", "friction.sigma0=1e9"],
            "'friction.sigma0' = 1000000000.0: makes the run infeasible")


def test_an_unknown_engine_table_in_a_file_is_refused(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[backends.mujoko]\ntimestep = 1e-3\n")
    refused(["show", str(f)], "'backends.mujoko'")


@pytest.mark.parametrize("scenario, override, key", [
    ("fig05_solenoid_force", "study.options.points=0", "'study.options.points' = 0"),
    ("fig05_solenoid_force", "study.options.points=1e12", "'study.options.points'"),
    ("fig05_solenoid_force", "study.options.currents=[nan]", "'study.options.currents'"),
    ("fig05_solenoid_force", "study.options.distances=[0.001]",
     "'study.options.distances[0]'"),
    ("fig05_solenoid_force", "study.options.bogus=1", "'study.options.bogus'"),
    ("fig07_crank_kinematics", "study.options.samples=1e12", "'study.options.samples'"),
    ("fig07_crank_kinematics", "study.options.periods=nan", "'study.options.periods'"),
    ("fig08_friction:quick", "study.options.values=[]", "'study.options.values'"),
    ("fig08_friction:quick", "study.options.variable='nope'", "'study.options.variable'"),
    ("fig08_friction:quick", "study.options.key='rig.bogus'", "'rig.bogus'"),
])
def test_study_options_are_checked(scenario, override, key):
    refused(["show", scenario, "--set", override], key)


@pytest.mark.parametrize("override, key", [
    ("backends.mujoco.tolerance=inf", "'backends.mujoco.tolerance' = inf"),
    ("backends.mujoco.iterations=1e12", "'backends.mujoco.iterations'"),
    ("backends.mujoco.solref=[nan, 1]", "'backends.mujoco.solref'"),
    ("backends.pymunk.timestep=1e-300", "'backends.pymunk.timestep' = 1e-300"),
    ("backends.exudyn.timestep=1e-300", "'backends.exudyn.timestep' = 1e-300"),
    ("backends.reference.first_step=-1", "'backends.reference.first_step'"),
    ("backends.reference.max_step=nan", "'backends.reference.max_step'"),
])
def test_engine_options_are_checked_before_any_work(tmp_path, override, key):
    backend = override.split(".")[1]
    out = tmp_path / "o"
    refused(["run", "conservative:quick", "--backend", backend, "--set", override,
             "-o", str(out)], key)
    assert not out.exists()


@pytest.mark.parametrize("args, fragment", [
    (["--size", "0x0"], "--size '0x0'"),
    (["--size", "100000x100000"], "--size '100000x100000'"),
    (["--fps", "nan"], "--fps nan"),
    (["--fps", "0"], "--fps 0.0"),
    (["--seconds", "inf"], "--seconds inf"),
])
def test_render_settings_are_bounded(tmp_path, args, fragment):
    out = tmp_path / "v.mp4"
    refused(["render", "conservative:quick", "--backend", "pymunk", *args, "-o", str(out)],
            fragment)
    assert not out.exists()


def test_poincare_section_must_be_finite(tmp_path):
    refused(["poincare", "fig10_poincare_quasiperiodic:quick", "--section", "phi1=nan",
             "-o", str(tmp_path / "p")], "--section 'phi1=nan'")


# ---------------------------------------------------------------------------------------------
# bounded runs


def test_the_reference_stops_at_its_wall_clock_budget():
    sc = load_scenario("conservative", {"simulation.max_wall_time": 0.5, "rig.m1": 1e-9,
                                        "simulation.t_end": 0.5})
    ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == "budget_exceeded"
    assert ds.attrs["wall_time"] < 10.0
    assert ds.time.size >= 1 and np.all(np.isfinite(ds["l1"].values))


def test_a_run_within_its_budget_is_unchanged():
    sc = load_scenario("conservative:quick")
    a = pendulab.simulate(sc)
    b = pendulab.simulate(sc.replace(**{"simulation.max_wall_time": 86_400.0}))
    assert a.attrs["status"] == b.attrs["status"] == "completed"
    np.testing.assert_array_equal(a["l1"].values, b["l1"].values)


def test_the_scipy_reference_stops_at_its_budget():
    sc = load_scenario("conservative", {"simulation.max_wall_time": 0.2,
                                        "simulation.integrator": "scipy",
                                        "simulation.rtol": 1e-12, "simulation.atol": 1e-12})
    ds = pendulab.simulate(sc)
    assert ds.attrs["status"] == "budget_exceeded" and ds.time.size >= 1


def test_an_engine_stops_at_its_budget():
    sc = load_scenario("conservative", {"simulation.max_wall_time": 0.3,
                                        "simulation.t_end": 100.0})
    ds = pendulab.simulate(sc, backend="mujoco")
    assert ds.attrs["status"] == "budget_exceeded"
    assert 0 < float(ds.time[-1]) < 100.0 and ds.attrs["wall_time"] < 5.0


def test_a_one_sample_engine_run_completes():
    sc = load_scenario("conservative", {"simulation.t_end": 0.005})
    ds = pendulab.simulate(sc, backend="exudyn")
    assert ds.attrs["status"] == "completed" and ds.time.size == 1
    assert math.isfinite(float(ds["l1"][0]))


# ---------------------------------------------------------------------------------------------
# outputs


def test_output_that_is_a_file_fails_before_any_work(tmp_path, monkeypatch):
    import pendulab.studies

    def never(*a, **k):
        raise AssertionError("the run started")

    monkeypatch.setattr(pendulab.studies, "run_study", never)
    f = tmp_path / "existing"
    f.write_text("x")
    refused(["run", "conservative:quick", "-o", str(f)], f"output '{f}'")
    assert f.read_text() == "x"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_output_is_one_error_line(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        refused(["run", "conservative:quick", "-o", str(ro / "o")], "cannot be written")
    finally:
        ro.chmod(stat.S_IRWXU)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc")
def test_unwritable_report_fails_before_any_work_and_leaves_nothing():
    before = set(os.listdir("/"))
    refused(["validate", "conservative:quick", "--report", "/proc/r.html"], "'/proc/r.html'")
    assert set(os.listdir("/")) == before


def test_a_new_run_replaces_the_folder_whole(tmp_path):
    out = tmp_path / "o"
    assert run_cli("run", "conservative:quick", "--csv", "-o", str(out))[0] == 0
    assert (out / "trajectory.csv").exists()
    assert run_cli("run", "conservative:quick", "-o", str(out))[0] == 0
    assert (out / "trajectory.nc").exists() and not (out / "trajectory.csv").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_a_nul_in_a_scenario_file_name_is_refused(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('name = "a\\u0000b"\n')
    refused(["run", str(f), "-o", str(tmp_path / "o")], "'name'")


def test_scenario_errors_are_scenario_errors():
    with pytest.raises(ScenarioError, match="'simulation.max_steps'"):
        load_scenario("conservative", {"simulation.max_steps": float("nan")})
