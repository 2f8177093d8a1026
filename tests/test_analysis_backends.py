"""Every analysis command on an engine (``--backend mujoco``) through the system interface:
the quick variants, shortened with ``--set`` so that CI stays fast."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from pendulab.cli import main

# a coarser MuJoCo step (RK4, still well inside the orbit's resolution) halves the cost
FAST_MUJOCO = ["--set", "backends.mujoco.timestep=5e-4"]


def _run(*args: str) -> int:
    return main(["--no-progress", *args])


def test_sweep_on_mujoco_with_exponents_follows_the_reference(tmp_path):
    short = ["fig09_bifurcation:quick", "--values", "8.1,8.5", "--set", "sweep.periods=6",
             "--set", "sweep.record_from=2", "--set", "lyapunov.n_exponents=2",
             "--set", "lyapunov.transient=0", "--executor", "serial", "--fresh"]
    assert _run("sweep", *short, *FAST_MUJOCO, "--backend", "mujoco", "--lyapunov",
                "-o", str(tmp_path / "mj")) == 0
    mj = xr.open_dataset(tmp_path / "mj" / "orbit_diagram.nc").load()
    assert (tmp_path / "mj" / "orbit_diagram.png").is_file()
    assert mj.attrs["backend"] == "mujoco" and "forward-difference" in \
        mj.attrs["exponent_convention"]
    assert mj.sizes["point"] == 2 and np.all(mj["status"].values == "completed")
    assert np.all(np.isfinite(mj["lyapunov"].values)) and mj["lyapunov"].shape[-1] == 2
    assert _run("sweep", *short, "-o", str(tmp_path / "ref")) == 0
    ref = xr.open_dataset(tmp_path / "ref" / "orbit_diagram.nc").load()
    # the same stroboscopic samples to the engine's agreement with the reference model
    np.testing.assert_allclose(mj["l1"].values, ref["l1"].values, atol=1e-3)


@pytest.mark.parametrize("section", ["stroboscopic", "phi1=0+"])
def test_poincare_on_mujoco(tmp_path, section):
    args = ["poincare", "fig10_poincare_quasiperiodic:quick", "--set", "sweep.periods=10",
            "--set", "sweep.record_from=2", "--section", section, *FAST_MUJOCO]
    assert _run(*args, "--backend", "mujoco", "-o", str(tmp_path / "mj")) == 0
    assert _run(*args, "-o", str(tmp_path / "ref")) == 0
    mj = xr.open_dataset(tmp_path / "mj" / "poincare.nc").load()
    ref = xr.open_dataset(tmp_path / "ref" / "poincare.nc").load()
    assert (tmp_path / "mj" / "poincare.png").is_file()
    assert mj.attrs["backend"] == "mujoco" and mj.attrs["status"] == "completed"
    assert mj.sizes["crossing"] == ref.sizes["crossing"] >= 3
    np.testing.assert_allclose(mj["orbit_t"].values, ref["orbit_t"].values)
    # the paper's tolerance (rtol 1.5e-6) on the reference sets this agreement
    np.testing.assert_allclose(mj["section_state"].values, ref["section_state"].values,
                               atol=5e-3)
    np.testing.assert_allclose(mj["orbit_state"].values, ref["orbit_state"].values, atol=5e-3)


def test_lyapunov_on_mujoco_with_convergence_check(tmp_path, capsys):
    out = tmp_path / "mj"
    assert _run("lyapunov", "fig11_poincare_chaotic:quick", "--backend", "mujoco",
                "--set", "sweep.periods=5", "--set", "sweep.record_from=1",
                "--set", "lyapunov.n_exponents=3", "--set", "lyapunov.transient=0",
                *FAST_MUJOCO, "--check-convergence", "-o", str(out)) == 0
    printed = capsys.readouterr().out
    assert "lambda_3" in printed
    res = json.loads((out / "lyapunov.json").read_text())
    assert len(res["exponents"]) == 3 and len(res["exponents_fd_step"]) == 3
    assert res["exponents"] == sorted(res["exponents"], reverse=True)
    ds = xr.open_dataset(out / "lyapunov.nc").load()
    assert ds.attrs["backend"] == "mujoco" and ds.attrs["checks"] == "fd_step"
    assert ds.sizes["time"] == 4  # one re-orthonormalisation per forcing period
    # the finite-difference step barely matters: a 10x larger one moves the exponents little
    np.testing.assert_allclose(res["exponents_fd_step"], res["exponents"], atol=5e-3)


@pytest.mark.parametrize("command", ["poincare", "lyapunov", "sweep"])
def test_engine_user_errors_exit_2_with_one_line(tmp_path, capsys, command):
    sc = "fig10_poincare_quasiperiodic:quick"
    omega_0 = (["--values", "8.1,0", "--executor", "serial"] if command == "sweep"
               else ["--set", "excitation.omega=0"])
    assert _run(command, sc, "--backend", "mujoco", *omega_0, "-o", str(tmp_path / "a")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "omega" in err[0]
    assert _run(command, sc, "--backend", "no_such_engine", *omega_0[2:],
                "-o", str(tmp_path / "b")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_engine" in err[0]
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_engine_refusal_is_one_error_line_before_any_work(tmp_path, capsys):
    assert _run("poincare", "fig10_poincare_quasiperiodic:quick", "--backend", "mujoco",
                "--set", "friction.model=stick_slip", "-o", str(tmp_path / "a")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "friction.model" in err[0] and "stick_slip" in err[0]
