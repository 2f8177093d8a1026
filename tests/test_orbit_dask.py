"""`pendulab validate orbit:engine_agreement --executor dask://...` on a real cluster (a
scheduler and two workers, each a separate process on loopback, the fixtures of
test_dask_cluster.py): a worker SIGKILLed mid-run costs nothing but time, and the result is
the local run's, bit for bit. A validate process SIGKILLed mid-run loses nothing: ``--resume``
recomputes no finished omega and ends with the same result.
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_dask_cluster import _stop, _wait_for, cluster  # noqa: F401  (cluster: a fixture)

from pendulab.analysis.sweep import load_point
from pendulab.cli import main

pytest.importorskip("distributed")

# the smoke preset on MuJoCo: 2 omegas x 2 passes x 12 periods, two chains of ~2-8 s points
ENTRY = ["orbit:engine_agreement", "--preset", "smoke", "--backends", "mujoco"]
N_ENGINE_POINTS = 4


def _args(store: Path, executor: str, *extra: str) -> list[str]:
    return ["--no-progress", "validate", *ENTRY, "--executor", executor, "--store",
            str(store), *extra]


def _engine_points(store: Path) -> list[Path]:
    return sorted(store.glob("*-engines-*/points/*.npz"))


def _results(store: Path) -> dict[str, dict[str, np.ndarray]]:
    """The stored points' arrays and periods by file name (timings left out)."""
    out = {}
    for f in _engine_points(store):
        r = load_point(f.parent.parent, int(f.stem.split("_")[-1])).result
        out[f.name] = {**r.data, "period": np.array(r.attrs["period"]),
                       "final_state": np.asarray(r.final_state)}
    return out


def _rows(printed: str) -> list[str]:
    return [ln.split(", wall")[0] for ln in printed.splitlines() if ln.startswith("orbit ")]


@pytest.fixture(scope="module")
def local(tmp_path_factory) -> tuple[list[str], dict]:
    """The uninterrupted run, in this process on the serial executor."""
    store = tmp_path_factory.mktemp("local")
    r = subprocess.run([sys.executable, "-m", "pendulab.cli", *_args(store, "serial")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    return _rows(r.stdout), _results(store)


def _assert_same(printed: str, store: Path, local) -> None:
    rows, results = local
    assert _rows(printed) == rows
    got = _results(store)
    assert set(got) == set(results) and len(got) == N_ENGINE_POINTS
    for name, arrays in results.items():
        for key, value in arrays.items():
            np.testing.assert_array_equal(got[name][key], value, err_msg=f"{name} {key}")


def _start_until_points(cmd: list[str], store: Path, n: int) -> subprocess.Popen:
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: len(_engine_points(store)) >= n or proc.poll() is not None,
                  f"{n} stored engine points", timeout_s=200)
    except BaseException:
        _stop(proc)
        raise
    if proc.poll() is not None:
        raise AssertionError(f"the run ended before {n} points: {proc.communicate()[1]}")
    return proc


@pytest.mark.timeout(400)
def test_a_worker_killed_mid_run_changes_nothing(tmp_path, cluster, local):  # noqa: F811
    store = tmp_path / "dask"
    cmd = [sys.executable, "-m", "pendulab.cli", *_args(store, cluster.address)]
    proc = _start_until_points(cmd, store, 1)
    try:
        assert len(_engine_points(store)) < N_ENGINE_POINTS
        victim = cluster.busy_worker()
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=30)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        _stop(proc)
    assert proc.returncode == 0, stderr[-3000:]
    _assert_same(stdout, store, local)


@pytest.mark.timeout(400)
def test_a_killed_run_resumes_without_recomputing_a_finished_omega(tmp_path, capsys, local):
    store = tmp_path / "killed"
    cmd = [sys.executable, "-m", "pendulab.cli", *_args(store, "local", "--workers", "2")]
    proc = _start_until_points(cmd, store, 1)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    kept = {f: f.stat().st_mtime_ns for f in _engine_points(store)}
    assert 1 <= len(kept) < N_ENGINE_POINTS
    assert main(_args(store, "local", "--workers", "2", "--resume")) == 0
    printed = capsys.readouterr().out
    assert f"{len(kept)} of {N_ENGINE_POINTS} points from the store (mujoco)" in printed
    assert {f: f.stat().st_mtime_ns for f in kept} == kept  # none rewritten
    _assert_same(printed, store, local)
