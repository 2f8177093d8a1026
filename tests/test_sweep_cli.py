"""`pendulab sweep / poincare / lyapunov` end to end on tiny problems: SIGKILL + --resume, dask."""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pendulab.analysis.orbit_diagram import OrbitContext, orbit_chains, orbit_point
from pendulab.analysis.sweep import collect, run_sweep
from pendulab.cli import main
from pendulab.scenario import load_scenario

TINY = ["fig09_bifurcation:quick", "--values", "8.1:8.7:3", "--set", "sweep.periods=600",
        "--set", "sweep.record_from=580"]


def _cmd(out: Path, *extra: str) -> list[str]:
    return ["--no-progress", "sweep", *TINY, "--executor", "serial", *extra, "-o", str(out)]


def test_sweep_killed_then_resumed_equals_an_uninterrupted_run(tmp_path):
    # every run is a fresh CLI process, as a user runs them
    ref = tmp_path / "ref"
    r = subprocess.run([sys.executable, "-m", "pendulab.cli", *_cmd(ref)], timeout=300,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    full = xr.open_dataset(ref / "orbit_diagram.nc").load()
    assert full.sizes["point"] == 6 and (ref / "orbit_diagram.png").is_file()

    out = tmp_path / "killed"
    points = out / "store" / "points"
    proc = subprocess.Popen([sys.executable, "-m", "pendulab.cli", *_cmd(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if points.is_dir() and len(list(points.glob("*.npz"))) >= 2:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the sweep finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = {p.name: p.stat().st_ino for p in points.glob("*.npz")}
    assert 2 <= len(done) < 6
    assert not (out / "orbit_diagram.nc").exists()  # output appears whole or not at all

    r = subprocess.run([sys.executable, "-m", "pendulab.cli", *_cmd(out, "--resume")],
                       timeout=300, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    again = xr.open_dataset(out / "orbit_diagram.nc").load()
    assert {p.name: p.stat().st_ino for p in points.glob("*.npz") if p.name in done} == done
    assert again.attrs["points_computed"] == 6 - len(done)  # none recomputed
    for var in ("l1", "state", "final_state", "period", "status"):
        np.testing.assert_array_equal(again[var].values, full[var].values)


QUICK = ["--no-progress", "sweep", "fig09_bifurcation:quick", "--values", "8.2,8.3", "--set",
         "sweep.periods=20", "--set", "sweep.record_from=10"]


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_failed_sweep_start_does_not_block_the_corrected_command(tmp_path, capsys):
    pytest.importorskip("distributed")
    out = tmp_path / "s"
    bad = f"dask://127.0.0.1:{_free_port()}?timeout=0.5"
    assert main([*QUICK, "--executor", bad, "-o", str(out)]) == 2
    err = _one_error_line(capsys)
    assert "cannot reach the dask scheduler" in err and "0.5 s" in err
    assert not out.exists()
    # the corrected command, without --resume, and with other values than the failed one
    assert main([*QUICK, "--values", "8.4", "--executor", "serial", "-o", str(out)]) == 0
    with xr.open_dataset(out / "orbit_diagram.nc") as ds:
        assert ds.sizes["point"] == 2


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--values", ","], "the sweep has no values"),
        (["--values", "8.2:8.3:0"], "the sweep has no values"),
        (["--param2", "excitation.f0", "--values2", ","], "the sweep has no values"),
        (["--executor", "dask://127.0.0.1:notaport"], "--executor 'dask://127.0.0.1:notaport'"),
        (["--executor", "dask://127.0.0.1:1?timeout=0"], "timeout='0' must be seconds"),
        (["--executor", "dask://127.0.0.1:1?wait=1"], "unknown option 'wait'"),
        (["--executor", "dask"], "--executor 'dask' is unknown"),
    ],
)
def test_bad_sweep_requests_are_one_clear_error_line(tmp_path, capsys, extra, needle):
    out = tmp_path / "s"
    assert main([*QUICK, "--executor", "serial", *extra, "-o", str(out)]) == 2
    err = _one_error_line(capsys)
    assert needle in err and "list index" not in err
    assert not (out / "store" / "sweep.json").exists()


def test_damaged_stores_are_named_with_what_to_type(tmp_path, capsys):
    out = tmp_path / "s"
    args = [*QUICK, "--executor", "serial", "-o", str(out)]
    assert main(args) == 0
    capsys.readouterr()
    (out / "store" / "points" / "000001.npz").write_bytes(b"")
    assert main([*args, "--resume"]) == 2
    err = _one_error_line(capsys)
    assert "cannot read point file" in err and "--resume" in err
    (out / "store" / "points" / "000001.npz").unlink()
    (out / "store" / "sweep.json").write_text("{")
    assert main([*args, "--resume"]) == 2
    err = _one_error_line(capsys)
    assert "sweep.json" in err and "delete" in err
    (out / "store" / "sweep.json").unlink()
    assert main([*args, "--resume"]) == 2
    assert "holds points but no sweep.json" in _one_error_line(capsys)


def test_sweep_without_resume_refuses_an_existing_store(tmp_path, capsys):
    out = tmp_path / "s"
    args = ["--no-progress", "sweep", "fig09_bifurcation:quick", "--values", "8.2",
            "--set", "sweep.periods=20", "--set", "sweep.record_from=10", "--executor",
            "serial", "-o", str(out)]
    assert main(args) == 0
    capsys.readouterr()
    assert main(args) == 2
    err = _one_error_line(capsys)
    assert "already holds a sweep" in err and "--resume" in err
    assert "resume=True" not in err and "overwrite" not in err  # no Python-only option names
    assert main([*args[:-2], "--values", "bad", "-o", str(out)]) == 2


def test_dask_executor_equals_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    ctx = OrbitContext(load_scenario("fig09_bifurcation",
                                     {"sweep.periods": 40, "sweep.record_from": 30}))
    chains = orbit_chains("excitation.omega", [8.2, 8.4, 8.6])
    run_sweep(orbit_point, chains, tmp_path / "local", context=ctx, executor="local",
              n_workers=2, progress=False)
    with (
        distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                 dashboard_address=None, silence_logs=logging.ERROR) as cluster,
        distributed.Client(cluster) as client,
    ):
        run_sweep(orbit_point, chains, tmp_path / "dask", context=ctx, executor=client,
                  progress=False)
    a, b = collect(tmp_path / "local"), collect(tmp_path / "dask")
    for var in ("l1", "state", "final_state", "status", "period"):
        np.testing.assert_array_equal(a[var].values, b[var].values)


def test_two_parameter_map_and_poincare_and_lyapunov_cli(tmp_path):
    out = tmp_path / "map"
    assert main(["--no-progress", "sweep", "fig09_bifurcation:quick", "--values", "8.2,8.5",
                 "--param2", "excitation.f0", "--values2", "0.04,0.046", "--set",
                 "sweep.periods=30", "--set", "sweep.record_from=20", "--set",
                 "lyapunov.transient=1", "--lyapunov", "--executor", "serial",
                 "-o", str(out)]) == 0
    ds = xr.open_dataset(out / "orbit_diagram.nc")
    assert ds.sizes["point"] == 4 and (out / "parameter_map.png").is_file()
    assert "no structural zero" in ds.attrs["exponent_convention"]
    assert ds["lyapunov"].shape == (4, 1)

    pc = tmp_path / "pc"
    assert main(["--no-progress", "poincare", "fig10_poincare_quasiperiodic:quick",
                 "--section", "phi1=0+", "-o", str(pc)]) == 0
    p = xr.open_dataset(pc / "poincare.nc")
    assert p.sizes["crossing"] > 10 and (pc / "poincare.png").is_file()
    np.testing.assert_allclose(p["section_state"].values[:, 2], 0.0, atol=1e-9)

    ly = tmp_path / "ly"
    assert main(["--no-progress", "lyapunov", "fig11_poincare_chaotic:quick", "--set",
                 "sweep.periods=20", "--set", "sweep.record_from=10", "-o", str(ly)]) == 0
    r = xr.open_dataset(ly / "lyapunov.nc")
    assert r.sizes["exponent"] == 8
    assert abs(r.attrs["sum"] - r.attrs["trace_average"]) < 1e-5 * abs(r.attrs["sum"])
