"""The command line: outputs, exit codes, clean errors and no partial output."""

from __future__ import annotations

import contextlib
import io
import re
import subprocess
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st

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
    assert "omega = 8.5" in text and "hash " in text


def test_console_script_entry_point():
    r = subprocess.run([sys.executable, "-m", "pendulab.cli", "show", "sam_limit"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and 'connection = "none"' in r.stdout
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


@pytest.mark.parametrize("command", ["poincare", "lyapunov"])
def test_zero_forcing_frequency_is_a_user_error(tmp_path, capsys, command):
    """Regression: omega = 0 has no forcing period; it used to escape as a traceback."""
    scenario = {"poincare": "fig10_poincare_quasiperiodic:quick",
                "lyapunov": "fig11_poincare_chaotic:quick"}[command]
    out = tmp_path / "o"
    assert run_cli(command, scenario, "--set", "excitation.omega=0", "-o", str(out)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: scenario key 'excitation.omega' = 0.0")
    assert not out.exists()


@pytest.mark.parametrize("args, fragment", [
    (["run"], "pendulab run: the following arguments are required: scenario"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["sweep", "fig09_bifurcation:quick", "--values", "a:b", "-o", "{out}"], "--values 'a:b'"),
    (["sweep", "fig09_bifurcation:quick", "--param", "rig.bogus", "-o", "{out}"],
     "'rig.bogus'"),
    (["sweep", "fig09_bifurcation:quick", "--backend", "nope", "-o", "{out}"], "backend 'nope'"),
    (["poincare", "fig10_poincare_quasiperiodic:quick", "--section", "phi9=0", "-o", "{out}"],
     "--section 'phi9=0'"),
    (["track", "{out}.mp4", "-o", "{out}"], "does not exist"),
    (["render", "conservative:quick", "--size", "big", "-o", "{out}.mp4"], "--size 'big'"),
    (["render", "conservative:quick", "--backend", "exudyn", "-o", "{out}.mp4"],
     "--backend 'exudyn'"),
])
def test_every_command_maps_user_errors_to_one_line(tmp_path, capsys, args, fragment):
    out = tmp_path / "o"
    assert run_cli(*(a.replace("{out}", str(out)) for a in args)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert fragment in err[0]
    assert not list(tmp_path.iterdir())


def test_a_real_bug_keeps_its_traceback(monkeypatch):
    """Only user errors are mapped: a ValueError from a bug is not turned into a message."""
    import pendulab.cli

    def broken(args):
        raise ValueError("a bug")

    monkeypatch.setattr(pendulab.cli, "cmd_show", broken)
    with pytest.raises(ValueError, match="a bug"):
        run_cli("show", "conservative")


_cli_keys = st.one_of(
    st.text(alphabet=st.characters(blacklist_characters="=\n\r", blacklist_categories=("Cs",)),
            max_size=30),
    st.lists(st.sampled_from(["rig", "M", "Ln", "k", "initial", "l1", "friction", "mu", "coils",
                              "duty", "sweep", "periods", "bogus"]),
             min_size=1, max_size=3).map(".".join),
)
_cli_values = st.one_of(st.text(max_size=12), st.sampled_from(
    ["-1", "0", "2.5", "1e9", "nan", "[1, 2]", "[-1, 0]", "true", "'spring'"]))


@given(_cli_keys, _cli_values)
def test_hypothesis_bad_overrides_name_the_key(key, value):
    """``show --set KEY=VALUE`` prints the scenario or one error line naming KEY in full."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        # --set=... : a key that starts with "-" must not read as an option of its own
        code = run_cli("show", "conservative", f"--set={key}={value}")
    lines = err.getvalue().strip().splitlines()
    if code == 0:
        assert not lines
        return
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), lines
    name = key.strip()
    # quoted as the key at fault, or (a cross-field rule) named as the bound it sets
    assert f"'{name}'" in lines[0] or repr(name) in lines[0] or (
        "." in name and re.search(rf"(?<![\w.]){re.escape(name)}(?![\w.])", lines[0])), lines[0]


def test_run_on_a_comma_list_of_backends_writes_one_folder_each(tmp_path, capsys):
    out = tmp_path / "two"
    assert run_cli("run", "engine_agreement:quick", "--backend", "reference,pymunk", "--set",
                   "simulation.t_end=0.1", "-o", str(out)) == 0
    printed = capsys.readouterr().out.splitlines()
    for backend in ("reference", "pymunk"):
        path = out / backend / "trajectory.nc"
        assert read_trajectory(path).attrs["backend"] == backend
        assert f"wrote: {path}" in printed
    assert all(line.startswith("wrote: ") for line in printed)
