"""The command line: outputs, exit codes, clean errors and no partial output."""

from __future__ import annotations

import subprocess
import sys

import pytest

from pendulab.cli import main
from pendulab.trajectory import read_trajectory


def run_cli(*args: str) -> int:
    return main(["--no-progress", *args])


def test_run_writes_trajectory_and_plots(tmp_path):
    out = tmp_path / "run"
    assert run_cli("run", "conservative:quick", "-o", str(out), "--csv") == 0
    ds = read_trajectory(out / "trajectory.nc")
    assert ds.attrs["status"] == "completed"
    assert ds.attrs["scenario"] == "conservative:quick"
    assert ds["slack"].dtype == bool
    for f in ("time_histories.png", "phase_planes.png", "trajectory.csv"):
        assert (out / f).stat().st_size > 1000
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_run_with_overrides_and_backend(tmp_path):
    out = tmp_path / "mj"
    assert run_cli("run", "engine_agreement:quick", "--backend", "mujoco", "--set",
                   "simulation.t_end=0.2", "-o", str(out)) == 0
    ds = read_trajectory(out / "trajectory.nc")
    assert ds.attrs["backend"] == "mujoco"
    assert float(ds["time"].values[-1]) == pytest.approx(0.2)


@pytest.mark.parametrize("args, fragment", [
    (["run", "conservative:quick", "--set", "rig.M=-1"], "'rig.M' = -1"),
    (["run", "no_such_scenario"], "not found"),
    (["run", "conservative:quick", "--set", "rig.bogus=1"], "'rig.bogus'"),
    (["run", "conservative:quick", "--backend", "nope"], "backend 'nope'"),
    (["run", "conservative:quick", "--set", "backends.mujoco.timestep=-1", "--backend",
      "mujoco"], "backends.mujoco.timestep"),
    (["show", "conservative", "--set", "simulation.rtol=-1"], "'simulation.rtol'"),
    (["run", "conservative", "--set", "initial.l1=100"], "'initial.l1' = 100"),
    (["run", "conservative", "--set", "novalue"], "expected key=value"),
])
def test_user_errors_exit_2_with_one_message(tmp_path, capsys, args, fragment):
    out = tmp_path / "o"
    assert run_cli(*args, *(["-o", str(out)] if args[0] == "run" else [])) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    assert fragment in err[0]
    assert not out.exists()
    assert not list(tmp_path.iterdir())


def test_failure_midway_leaves_no_partial_output(tmp_path, monkeypatch):
    import pendulab.plots

    def boom(*a, **k):
        raise RuntimeError("plotting failed")

    monkeypatch.setattr(pendulab.plots, "trajectory_plots", boom)
    out = tmp_path / "o"
    with pytest.raises(RuntimeError):
        run_cli("run", "conservative:quick", "-o", str(out))
    assert not out.exists()
    assert not list(tmp_path.iterdir())


def test_list_and_show(capsys):
    assert run_cli("list") == 0
    text = capsys.readouterr().out
    for name in ("fig09_bifurcation", "conservative:quick", "reference", "mujoco", "exudyn",
                 "pymunk"):
        assert name in text
    assert run_cli("show", "fig09_bifurcation", "--set", "excitation.omega=8.5") == 0
    text = capsys.readouterr().out
    assert '"omega": 8.5' in text and '"hash"' in text


def test_console_script_entry_point():
    r = subprocess.run([sys.executable, "-m", "pendulab.cli", "show", "sam_limit"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and '"connection": "none"' in r.stdout
    r = subprocess.run([sys.executable, "-m", "pendulab.cli", "run", "x.toml"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_demo_quick(tmp_path):
    out = tmp_path / "demo"
    assert run_cli("demo", "--quick", "-o", str(out)) == 0
    for f in ("report.html", "rig.mp4", "tracks.nc", "engines_overlay.png", "summary.json"):
        assert (out / f).exists(), f
    for b in ("reference", "mujoco", "exudyn", "pymunk"):
        assert (out / "backends" / b / "trajectory.nc").exists()


@pytest.mark.parametrize("scenario, png", [
    ("fig05_solenoid_force", "fig05_solenoid_force_distance.png"),
    ("fig07_crank_kinematics", None),
    ("fig08_friction:quick", "family_l1.png"),
])
def test_paper_figure_scenarios_write_their_plots(tmp_path, scenario, png):
    out = tmp_path / "fig"
    assert run_cli("run", scenario, "-o", str(out)) == 0
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs, f"{scenario} wrote no plot"
    if png:
        assert png in pngs
