"""A killed ``pendulab continuation`` resumed with ``--resume``: no stored orbit is computed
again, and the branch equals an uninterrupted run's bit for bit."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

ARGS = ["continuation", "fig09_bifurcation:quick", "--param", "excitation.omega", "--range",
        "8.19:8.21"]


def _points(out) -> list[str]:
    folder = out / "store" / "points"
    return sorted(p.name for p in folder.glob("[01]_*.npz")) if folder.is_dir() else []


def test_killed_continuation_resumes_without_recomputing(tmp_path):
    import xarray as xr

    from pendulab.cli import main

    whole = tmp_path / "whole"
    assert main(["--no-progress", *ARGS, "-o", str(whole)]) == 0
    expected = xr.load_dataset(whole / "branch.nc", engine="h5netcdf")

    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "pendulab.cli", "--no-progress", *ARGS,
                             "-o", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while len(_points(out)) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the continuation finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    stored = _points(out)
    assert len(stored) >= 3 and not (out / "branch.nc").exists()

    # without --resume the store is refused (exit 2), and nothing is touched
    assert main(["--no-progress", *ARGS, "-o", str(out)]) == 2
    assert _points(out) == stored
    assert main(["--no-progress", *ARGS, "--resume", "-o", str(out)]) == 0
    got = xr.load_dataset(out / "branch.nc", engine="h5netcdf")
    assert got.attrs["orbits_resumed"] == len(stored)
    assert got.attrs["orbits_computed"] == len(_points(out)) - len(stored)
    assert got.attrs["orbits_computed"] + got.attrs["orbits_resumed"] == \
        expected.attrs["orbits_computed"]
    for name in ("param", "l1", "phi2_dot", "multiplier_real", "multiplier_imag", "stable"):
        np.testing.assert_array_equal(got[name].values, expected[name].values)
    # a different request is refused on the same store
    other = [*ARGS[:-1], "8.19:8.22", "--resume", "-o", str(out)]
    assert main(["--no-progress", *other]) == 2


@pytest.mark.parametrize("flags", [["--second-param", "excitation.f0"],
                                   ["--second-range", "0.04:0.05"],
                                   ["--second-param", "excitation.omega",
                                    "--second-range", "8:9"]])
def test_second_parameter_user_errors_exit_2(tmp_path, flags):
    from pendulab.cli import main

    assert main(["--no-progress", *ARGS, *flags, "-o", str(tmp_path / "c")]) == 2
    assert not (tmp_path / "c").exists()
