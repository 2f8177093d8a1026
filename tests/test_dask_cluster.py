"""`pendulab sweep --executor dask://...` against a real cluster: a scheduler and two workers,
each a separate process on loopback, as a user starts them.

A worker SIGKILLed mid-sweep costs nothing but time: its points run again on the other
worker, and after the other original worker dies too, on a replacement (on main this failed
with ``FuturesCancelledError``: the scattered context died with the workers that held it).
The result is the uninterrupted local one, bit for bit. An unreachable address or a scheduler
killed mid-sweep is one ``error:`` line, exit 2, and a store that ``--resume`` completes.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pendulab.cli import main

pytest.importorskip("distributed")

# Two continuation chains (up, down) of five points, ~0.5 s each: long enough that a kill
# lands while both workers compute, short enough for CI.
SWEEP = ["fig09_bifurcation:quick", "--values", "8.1:8.7:5", "--set", "sweep.periods=4000",
         "--set", "sweep.record_from=3980"]
N_POINTS = 10
START_TIMEOUT_S = 60.0


def _sweep_args(out: Path, executor: str, *extra: str) -> list[str]:
    return ["--no-progress", "sweep", *SWEEP, "--executor", executor, *extra, "-o", str(out)]


def _cli(out: Path, executor: str, *extra: str) -> list[str]:
    return [sys.executable, "-m", "pendulab.cli", *_sweep_args(out, executor, *extra)]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=30)


def _wait_for(cond: Callable[[], bool], what: str, timeout_s: float = START_TIMEOUT_S) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{what} not reached within {timeout_s:g} s")
        time.sleep(0.05)


@dataclass
class Cluster:
    """A scheduler and its workers, each a process this test started (and stops)."""

    scheduler_file: Path
    logs: Path
    procs: list[subprocess.Popen] = field(default_factory=list)
    workers: dict[str, subprocess.Popen] = field(default_factory=dict)  # by worker address

    def start(self, name: str, cmd: list[str]) -> subprocess.Popen:
        with open(self.logs / f"{name}.log", "wb") as log:
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL)
        self.procs.append(proc)
        return proc

    @property
    def scheduler(self) -> subprocess.Popen:
        return self.procs[0]

    @property
    def address(self) -> str:
        """dask://127.0.0.1:PORT"""
        tcp = json.loads(self.scheduler_file.read_text())["address"]
        return "dask://" + tcp.removeprefix("tcp://")

    def _client(self):
        import distributed

        return distributed.Client(scheduler_file=str(self.scheduler_file), timeout=30,
                                  set_as_default=False)

    def add_workers(self, n: int) -> None:
        """Start ``n`` single-threaded workers without nanny (a killed one stays dead) and
        wait until the scheduler knows them."""
        new = [self.start(f"worker{len(self.procs)}", [
            sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
            str(self.scheduler_file), "--nthreads", "1", "--nworkers", "1", "--no-nanny",
            "--no-dashboard", "--host", "127.0.0.1", "--death-timeout", "60s"])
            for _ in range(n)]
        by_pid = {w.pid: w for w in new}
        with self._client() as client:
            def registered() -> bool:
                pids = client.run(os.getpid)
                return set(by_pid) <= set(pids.values())
            _wait_for(registered, f"{n} new workers")
            # without nanny the worker runs in the process we started: that is what we kill
            for addr, pid in client.run(os.getpid).items():
                if pid in by_pid:
                    self.workers[addr] = by_pid[pid]

    def busy_worker(self) -> subprocess.Popen:
        """A worker computing a point right now."""
        with self._client() as client:
            busy = [addr for addr, keys in client.processing().items() if keys]
        assert busy, "no worker is computing"
        return self.workers[busy[0]]


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[Cluster]:
    """A scheduler and two workers on loopback."""
    logs = tmp_path / "cluster-logs"
    logs.mkdir()
    c = Cluster(tmp_path / "scheduler.json", logs)
    try:
        # --idle-timeout / --death-timeout: should this test process die, they go too.
        c.start("scheduler", [
            sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
            "--port", "0", "--no-dashboard", "--scheduler-file", str(c.scheduler_file),
            "--idle-timeout", "300s"])
        _wait_for(lambda: c.scheduler_file.is_file() and c.scheduler_file.stat().st_size > 0,
                  "scheduler file")
        c.add_workers(2)
        yield c
    finally:
        for proc in reversed(c.procs):
            _stop(proc)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> xr.Dataset:
    """The uninterrupted sweep, in this process on the serial executor."""
    out = tmp_path_factory.mktemp("ref")
    assert main(_sweep_args(out, "serial")) == 0
    with xr.open_dataset(out / "orbit_diagram.nc") as ds:
        return ds.load()


def _assert_same_result(out: Path, reference: xr.Dataset) -> None:
    with xr.open_dataset(out / "orbit_diagram.nc") as ds:
        got = ds.load()
    assert got.sizes["point"] == N_POINTS
    assert set(got.variables) == set(reference.variables)
    for name in reference.variables:
        if not str(name).startswith("wall_s"):  # timings, the only thing allowed to differ
            np.testing.assert_array_equal(got[name].values, reference[name].values,
                                          err_msg=str(name))
    untimed = {"elapsed_s", "points_computed"}
    assert {k: v for k, v in got.attrs.items() if k not in untimed} == {
        k: v for k, v in reference.attrs.items() if k not in untimed}


def _stored(out: Path) -> set[str]:
    points = out / "store" / "points"
    return {p.name for p in points.glob("*.npz")} if points.is_dir() else set()


def _run_until_points(cmd: list[str], out: Path, n: int) -> subprocess.Popen:
    """Start ``cmd``; return once ``n`` points are stored, the sweep still running."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: len(_stored(out)) >= n or proc.poll() is not None,
                  f"{n} stored points", timeout_s=90)
    except BaseException:
        _stop(proc)
        raise
    if proc.poll() is not None:
        raise AssertionError(f"the sweep ended before {n} points: {proc.communicate()[1]}")
    return proc


def _error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.strip()]


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)


@pytest.mark.timeout(180)
def test_killed_workers_change_nothing(tmp_path, cluster, reference):
    out = tmp_path / "dask"
    proc = _run_until_points(_cli(out, cluster.address), out, 1)
    try:
        first, second = list(cluster.workers.values())
        busy = cluster.busy_worker()
        _kill(busy)  # the other worker carries on
        # A replacement joins (as a nanny's restart would) and the other original goes too:
        # every process that held anything of the sweep at its start is gone.
        cluster.add_workers(1)
        assert proc.poll() is None and len(_stored(out)) < N_POINTS
        _kill(second if busy is first else first)
        _, stderr = proc.communicate(timeout=150)
    finally:
        _stop(proc)
    assert proc.returncode == 0, stderr[-3000:]
    _assert_same_result(out, reference)


@pytest.mark.timeout(120)
def test_an_unreachable_scheduler_is_one_error_line_and_blocks_nothing(tmp_path, reference):
    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "unreachable"
    t0 = time.monotonic()
    r = subprocess.run(_cli(out, f"dask://127.0.0.1:{port}?timeout=2"), capture_output=True,
                       text=True, timeout=60)
    elapsed = time.monotonic() - t0
    assert r.returncode == 2, r.stderr[-3000:]
    lines = _error_lines(r.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: cannot reach the dask scheduler")
    assert f"127.0.0.1:{port}" in lines[0]
    assert elapsed < 30  # the 2 s connect limit, not distributed's 30 s default
    assert not out.exists()  # the failed start left nothing behind
    # the corrected command, as typed the first time, is not told to --resume
    assert main(_sweep_args(out, "serial")) == 0
    _assert_same_result(out, reference)


@pytest.mark.timeout(180)
def test_a_scheduler_killed_mid_sweep_is_one_error_line_and_resumable(tmp_path, cluster,
                                                                      reference):
    out = tmp_path / "lost"
    proc = _run_until_points(_cli(out, cluster.address), out, 1)
    try:
        cluster.scheduler.send_signal(signal.SIGKILL)
        cluster.scheduler.wait(timeout=30)
        killed = time.monotonic()
        _, stderr = proc.communicate(timeout=60)
        after_kill_s = time.monotonic() - killed
    finally:
        _stop(proc)
    assert proc.returncode == 2, stderr[-3000:]
    assert after_kill_s < 20, after_kill_s  # noticed at once, not after a long timeout
    lines = _error_lines(stderr)
    assert len(lines) == 1, stderr[-3000:]
    assert lines[0].startswith("error: lost the connection to the dask scheduler")
    assert "--resume" in lines[0]
    kept = _stored(out)
    assert 1 <= len(kept) < N_POINTS
    assert main(_sweep_args(out, "serial", "--resume")) == 0
    with xr.open_dataset(out / "orbit_diagram.nc") as ds:
        assert ds.attrs["points_computed"] == N_POINTS - len(kept)  # none recomputed
    _assert_same_result(out, reference)
