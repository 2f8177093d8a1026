"""SIGKILL ``pendulab run`` at random moments: the output folder is always the old run's or
the new run's, never a mix, and the next run leaves no staging folder behind."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

OLD = {"trajectory.nc", "trajectory.csv", "time_histories.png", "phase_planes.png"}
NEW = OLD - {"trajectory.csv"}


def _command(out: Path, csv: bool) -> list[str]:
    return [sys.executable, "-m", "pendulab.cli", "--no-progress", "run", "conservative:quick",
            "-o", str(out), *(["--csv"] if csv else [])]


def _run(out: Path, csv: bool) -> float:
    start = time.perf_counter()
    subprocess.run(_command(out, csv), check=True, capture_output=True,
                   env={**os.environ, "PENDULAB_PROGRESS": "0"})
    return time.perf_counter() - start


def _files(out: Path) -> set[str]:
    return {p.name for p in out.iterdir()}


def test_sigkill_at_random_moments_leaves_old_or_new_output(tmp_path):
    out = tmp_path / "o"
    duration = _run(out, csv=True)  # the old output has a CSV, the new one has none
    assert _files(out) == OLD
    rng = random.Random(18)
    for _ in range(10):
        proc = subprocess.Popen(_command(out, csv=False), stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL,
                                env={**os.environ, "PENDULAB_PROGRESS": "0"})
        time.sleep(rng.uniform(0.2, 1.1) * duration)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        assert _files(out) in (OLD, NEW)
    _run(out, csv=False)
    assert _files(out) == NEW
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"], "staging folders remain"
