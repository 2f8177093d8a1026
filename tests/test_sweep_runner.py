"""Tests of the generic sweep machinery (chains, executors, atomic store, resume)."""

from __future__ import annotations

import json
import logging
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr
from hypothesis import given
from hypothesis import strategies as st

from pendulab.analysis.sweep import (
    Point,
    PointResult,
    StoredPoint,
    SweepError,
    collect,
    continuation_chains,
    fresh_chains,
    grid_chains,
    load_point,
    make_chains,
    run_sweep,
    split_chain,
)
from pendulab.analysis.sweep import runner as runner_module
from pendulab.analysis.sweep.chains import canonical_chains
from pendulab.analysis.sweep.executors import (
    DEFAULT_CONNECT_TIMEOUT_S,
    LostTask,
    SerialExecutor,
    executor_kind,
    parse_dask_address,
)
from pendulab.analysis.sweep.runner import MAX_RESUBMITS
from pendulab.analysis.sweep.store import PointStore, sweep_definition

HASH = "toy-logistic-v1"  # explicit context hash: sleep/log settings do not change results
N_POINTS = 20


def logistic_point(params: dict[str, Any], state: np.ndarray | None, context: Any) -> PointResult:
    """Logistic map: transient, then a parameter-dependent (ragged) number of samples."""
    r = float(params["r"])
    x0 = 0.5 if state is None else float(state[0])
    if context.get("fail_above") is not None and r > context["fail_above"]:
        raise RuntimeError(f"toy failure at r={r}")
    x = x0
    for _ in range(context.get("transient", 200)):
        x = r * x * (1.0 - x)
    n = 3 + int(round(r * 10)) % 4  # 3..6 samples: exercises NaN padding in collect
    samples = np.empty(n)
    for i in range(n):
        x = r * x * (1.0 - x)
        samples[i] = x
    lyap = float(np.mean(np.log(np.abs(r * (1.0 - 2.0 * samples)))))
    if context.get("sleep"):
        time.sleep(context["sleep"])  # lets a SIGKILL land mid-sweep
    if context.get("log"):
        # The log is how the tests see which points were really computed (and how often).
        with open(context["log"], "a") as fh:
            fh.write(f"{r!r}\n")
    return PointResult(
        data={"samples": samples, "lyap": np.float64(lyap), "initial": np.array([x0])},
        attrs={"status": "ok", "n": n},
        final_state=np.array([x]),
        dims={"samples": ("sample",)},
    )


def toy_chains() -> list[list[Point]]:
    # Two continuation chains with distinct r values, so the log identifies each point.
    return continuation_chains(
        "r", np.linspace(2.9, 3.95, N_POINTS), both_directions=False, n_chunks=2
    )


def run_child(store: str, log: str) -> None:
    """Entry point of the subprocess that gets SIGKILLed."""
    run_sweep(
        logistic_point,
        toy_chains(),
        store,
        context={"sleep": 0.1, "log": log},
        context_hash=HASH,
        executor="local",
        n_workers=2,
        progress=False,
    )


def reference(tmp_path: Path) -> xr.Dataset:
    run_sweep(
        logistic_point,
        toy_chains(),
        tmp_path / "ref",
        context={},
        context_hash=HASH,
        executor="serial",
        progress=False,
    )
    return collect(tmp_path / "ref")


def assert_bitwise_equal(a: xr.Dataset, b: xr.Dataset) -> None:
    xr.testing.assert_identical(a, b)
    for name in a.variables:
        assert a[name].dtype == b[name].dtype, name
        assert a[name].values.tobytes() == b[name].values.tobytes(), name


def point_files(store: Path) -> dict[str, tuple[int, int]]:
    return {
        e.name: (e.stat().st_ino, e.stat().st_mtime_ns)
        for e in os.scandir(store / "points")
        if e.name.endswith(".npz") and not e.name.startswith(".")
    }


def test_serial_sweep_collects_ragged_points_in_index_order(tmp_path: Path) -> None:
    ds = reference(tmp_path)
    assert ds.sizes["point"] == N_POINTS
    np.testing.assert_array_equal(ds["point"], np.arange(N_POINTS))
    np.testing.assert_array_equal(ds["r"], np.linspace(2.9, 3.95, N_POINTS))
    np.testing.assert_array_equal(ds["chain"], [0] * 10 + [1] * 10)
    np.testing.assert_array_equal(ds["step"], list(range(10)) * 2)
    counts = ds["samples_count"].values
    np.testing.assert_array_equal(counts, ds["n"].values)
    assert len(set(counts)) > 1  # really ragged
    for i, n in enumerate(counts):
        assert np.isfinite(ds["samples"].values[i, :n]).all()
        assert np.isnan(ds["samples"].values[i, n:]).all()
    assert ds["samples"].dims == ("point", "sample")
    assert set(ds["status"].values) == {"ok"}
    # Continuation: each point starts from the previous final state of its own chain only.
    init, final = ds["initial"].values[:, 0], ds["final_state"].values[:, 0]
    for i in range(N_POINTS):
        expected = 0.5 if ds["step"].values[i] == 0 else final[i - 1]
        assert init[i] == expected
    assert ds.attrs["n_points_total"] == N_POINTS == ds.attrs["n_points_finished"]


def test_sigkill_half_way_then_resume_equals_uninterrupted(tmp_path: Path) -> None:
    ref = reference(tmp_path)
    store, log = tmp_path / "killed", tmp_path / "computed.log"
    here = Path(__file__).resolve().parent
    code = (
        f"import sys; sys.path[:0] = [{str(here)!r}, {str(here.parent)!r}]; "
        f"import {__name__} as t; t.run_child(sys.argv[1], sys.argv[2])"
    )
    with open(tmp_path / "child.err", "w") as err:
        proc = subprocess.Popen([sys.executable, "-c", code, str(store), str(log)], stderr=err)
        deadline = time.monotonic() + 60
        while True:
            n = len(point_files(store)) if (store / "points").is_dir() else 0
            if n >= N_POINTS // 2:
                break
            assert proc.poll() is None, (tmp_path / "child.err").read_text()
            assert time.monotonic() < deadline, "child made no progress"
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    before = point_files(store)  # the parent is the only writer, so this set is now frozen
    assert 0 < len(before) < N_POINTS, "the kill did not land mid-sweep"

    res = run_sweep(
        logistic_point,
        toy_chains(),
        store,
        context={"sleep": 0.0, "log": str(log)},
        context_hash=HASH,
        executor="local",
        n_workers=2,
        resume=True,
        progress=False,
    )
    assert res.n_already_done == len(before)
    assert len(res.computed) == N_POINTS - len(before)
    assert_bitwise_equal(collect(store), ref)
    after = point_files(store)
    assert set(after) == {f"{i:06d}.npz" for i in range(N_POINTS)}
    assert sorted(os.listdir(store / "points")) == sorted(after)  # no temp file left
    for name, ident in before.items():
        assert after[name] == ident, f"{name} was rewritten"
    # A stored point was computed exactly once; only unstored ones may appear twice (an orphan
    # worker may finish the point it was on after the kill, but nobody stores that result).
    times = Counter(float(x) for x in log.read_text().split())
    r = ref["r"].values
    for name in before:
        assert times[r[int(name[:6])]] == 1, name
    assert set(times) == set(r)
    assert {int(i) for i in res.computed}.isdisjoint(int(n[:6]) for n in before)


def test_dask_localcluster_matches_local_executor(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    chains = continuation_chains("r", np.linspace(3.0, 3.9, 6), n_chunks=1)  # up + down
    chains += fresh_chains("r", [3.3, 3.7])
    chains = make_chains([[dict(p.params) for p in c] for c in chains])
    kw: dict[str, Any] = {"context": {"transient": 50}, "progress": False}
    run_sweep(logistic_point, chains, tmp_path / "local", executor="local", n_workers=2, **kw)
    local = collect(tmp_path / "local")
    with (
        distributed.LocalCluster(
            n_workers=2,
            processes=True,
            threads_per_worker=1,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        run_sweep(logistic_point, chains, tmp_path / "client", executor=client, **kw)
        address = "dask://" + cluster.scheduler_address.removeprefix("tcp://")
        run_sweep(logistic_point, chains, tmp_path / "address", executor=address, **kw)
    assert_bitwise_equal(collect(tmp_path / "client"), local)
    assert_bitwise_equal(collect(tmp_path / "address"), local)


def test_resume_refuses_a_different_sweep(tmp_path: Path) -> None:
    store = tmp_path / "s"
    kw: dict[str, Any] = {"executor": "serial", "progress": False, "context": {"transient": 5}}
    run_sweep(logistic_point, toy_chains(), store, **kw)
    other_values = continuation_chains(
        "r", np.linspace(2.9, 3.9, N_POINTS), n_chunks=2, both_directions=False
    )
    other_split = continuation_chains(
        "r", np.linspace(2.9, 3.95, N_POINTS), n_chunks=4, both_directions=False
    )
    with pytest.raises(SweepError, match="differs.*chain 0: stored point"):
        run_sweep(logistic_point, other_values, store, resume=True, **kw)
    with pytest.raises(SweepError, match="number of chains"):
        run_sweep(logistic_point, other_split, store, resume=True, **kw)
    with pytest.raises(SweepError, match="context_hash"):
        run_sweep(
            logistic_point, toy_chains(), store, resume=True, **{**kw, "context": {"transient": 6}}
        )


def test_resume_of_a_complete_sweep_computes_nothing(tmp_path: Path, capsys: Any) -> None:
    store, log = tmp_path / "s", tmp_path / "log"
    ctx = {"transient": 5, "log": str(log)}
    run_sweep(
        logistic_point,
        toy_chains(),
        store,
        context=ctx,
        context_hash=HASH,
        executor="serial",
        progress=False,
    )
    logged, files = log.read_text(), point_files(store)
    res = run_sweep(
        logistic_point,
        toy_chains(),
        store,
        context=ctx,
        context_hash=HASH,
        executor="local",
        resume=True,
        progress=True,
    )
    assert res.computed == [] and res.n_already_done == N_POINTS
    assert log.read_text() == logged and point_files(store) == files
    assert f"{N_POINTS}/{N_POINTS}" in capsys.readouterr().err  # bar counts stored points


def test_existing_store_needs_resume_or_overwrite(tmp_path: Path) -> None:
    store = tmp_path / "s"
    kw: dict[str, Any] = {"executor": "serial", "progress": False, "context": {"transient": 5}}
    run_sweep(logistic_point, toy_chains(), store, **kw)
    with pytest.raises(SweepError, match="already holds a sweep"):
        run_sweep(logistic_point, toy_chains(), store, **kw)
    small = fresh_chains("r", [3.1, 3.2])
    run_sweep(logistic_point, small, store, overwrite=True, **kw)
    assert collect(store).sizes["point"] == 2


def test_failed_point_keeps_finished_points_and_resume_completes(tmp_path: Path) -> None:
    ref = reference(tmp_path)
    store = tmp_path / "s"
    r = ref["r"].values
    # r > r[12] fails at the 4th point of chain 1; chain 0 must still run to its end.
    bad = {"fail_above": float(r[12])}
    failed = r"point 13 \(r=.*\) failed, RuntimeError: toy failure.*--resume"
    with pytest.raises(SweepError, match=failed) as info:
        run_sweep(
            logistic_point,
            toy_chains(),
            store,
            context=bad,
            context_hash=HASH,
            executor="serial",
            progress=False,
        )
    assert isinstance(info.value.__cause__, RuntimeError)
    stored = sorted(int(n[:6]) for n in point_files(store))
    assert stored == list(range(10)) + [10, 11, 12]
    run_sweep(
        logistic_point,
        toy_chains(),
        store,
        context={},
        context_hash=HASH,
        executor="local",
        n_workers=2,
        resume=True,
        progress=False,
    )
    assert_bitwise_equal(collect(store), ref)


def test_stale_temp_files_are_not_points_and_are_cleaned(tmp_path: Path) -> None:
    store = tmp_path / "s"
    chains = toy_chains()
    kw: dict[str, Any] = {"executor": "serial", "progress": False, "context": {}}
    run_sweep(logistic_point, [chains[0][:3]], store, **kw)
    stale = store / "points" / ".000003.npz.x1y2.tmp"  # as left by a kill during a write
    stale.write_bytes(b"PK\x03\x04 truncated")
    assert collect(store).sizes["point"] == 3
    run_sweep(logistic_point, [chains[0][:5]], tmp_path / "other", **kw)
    with pytest.raises(SweepError, match="differs"):
        run_sweep(logistic_point, [chains[0][:5]], store, resume=True, **kw)
    run_sweep(logistic_point, [chains[0][:3]], store, resume=True, **kw)
    assert not stale.exists()


def test_point_file_round_trip(tmp_path: Path) -> None:
    store = PointStore(tmp_path)
    store.prepare()
    result = PointResult(
        data={
            "i": np.arange(6, dtype=np.int16).reshape(2, 3),
            "c": np.array([1 + 2j]),
            "b": np.array(True),
            "f": np.array([np.nan, -0.0, 1e-300]),
        },
        attrs={"status": "diverged", "n": 3, "t": 0.1 + 0.2, "ok": False},
        final_state=None,
        dims={"i": ("a", "b")},
    )
    store.write_point(StoredPoint(7, 2, 1, {"x": 0.1, "mode": "up"}, result))
    back = load_point(tmp_path, 7)
    assert (back.index, back.chain, back.step) == (7, 2, 1)
    assert back.params == {"x": 0.1, "mode": "up"}
    assert back.result.attrs == result.attrs
    assert back.result.final_state is None
    assert back.result.dims == {"i": ("a", "b")}
    assert back.result.data.keys() == result.data.keys()
    for k, v in result.data.items():
        assert back.result.data[k].dtype == v.dtype
        assert back.result.data[k].tobytes() == v.tobytes()


def test_bad_point_results_are_rejected(tmp_path: Path) -> None:
    with pytest.raises(SweepError, match="object dtype"):
        run_sweep(
            object_point,
            fresh_chains("r", [1.0]),
            tmp_path / "s",
            executor="serial",
            progress=False,
        )
    with pytest.raises(SweepError, match="appears twice"):
        run_sweep(
            logistic_point,
            [[Point(0, {"r": 3.0})], [Point(0, {"r": 3.1})]],
            tmp_path / "t",
            executor="serial",
            progress=False,
        )


def test_local_executor_needs_a_picklable_point_function(tmp_path: Path) -> None:
    with pytest.raises(SweepError, match="picklable"):
        run_sweep(
            lambda p, s, c: logistic_point(p, s, c),
            fresh_chains("r", [3.0]),
            tmp_path,
            context={},
            executor="local",
            progress=False,
        )
    with pytest.raises(SweepError, match="reserved"):
        run_sweep(logistic_point, fresh_chains("step", [3.0]), tmp_path / "t", progress=False)


def object_point(params: dict[str, Any], state: np.ndarray | None, context: Any) -> PointResult:
    return PointResult(data={"x": np.array([{"a": 1}], dtype=object)})


def test_store_is_locked_while_a_sweep_runs(tmp_path: Path) -> None:
    with PointStore(tmp_path).lock(), pytest.raises(SweepError, match="another sweep"):
        run_sweep(logistic_point, toy_chains(), tmp_path, executor="serial", progress=False)


def test_chain_builders() -> None:
    up_down = continuation_chains("w", [1.0, 2.0, 3.0], fixed={"a": 0.5})
    assert [[p.params["w"] for p in c] for c in up_down] == [[1.0, 2.0, 3.0], [3.0, 2.0, 1.0]]
    assert [p.index for c in up_down for p in c] == list(range(6))
    assert all(p.params["a"] == 0.5 for c in up_down for p in c)
    chunks = continuation_chains("w", range(5), n_chunks=2)
    assert [[p.params["w"] for p in c] for c in chunks] == [[0, 1, 2], [3, 4], [4, 3, 2], [1, 0]]
    grid = grid_chains("a", [1, 2], "b", [10, 20, 30])
    assert [[(p.params["a"], p.params["b"]) for p in c] for c in grid] == [
        [(1, 10), (1, 20), (1, 30)],
        [(2, 10), (2, 20), (2, 30)],
    ]
    assert [len(c) for c in fresh_chains("w", np.arange(4.0))] == [1, 1, 1, 1]
    # numpy scalars are stored as exact Python values, so the manifest is plain JSON
    assert json.dumps(sweep_definition(canonical_chains(fresh_chains("w", np.arange(2.0))), None))


@given(st.lists(st.integers(), max_size=40), st.integers(min_value=1, max_value=12))
def test_split_chain_is_a_contiguous_near_even_partition(values: list[int], k: int) -> None:
    chunks = split_chain(values, k)
    assert [v for c in chunks for v in c] == values
    assert len(chunks) == min(k, len(values))
    assert all(chunks) and (not chunks or max(map(len, chunks)) - min(map(len, chunks)) <= 1)


def test_split_chain_rejects_zero_chunks() -> None:
    with pytest.raises(ValueError):
        split_chain([1, 2], 0)


class LosingExecutor(SerialExecutor):
    """Serial, but the first ``losses`` runs of the points in ``lose`` come back lost, as when
    their dask worker dies."""

    def __init__(self, point_fn: Any, context: Any, lose: set[float], losses: int) -> None:
        super().__init__(point_fn, context)
        self.lose, self.losses = lose, losses
        self.runs: Counter[float] = Counter()
        self._params: dict[int, float] = {}

    def submit(self, params: dict[str, Any], state: np.ndarray | None) -> Any:
        fut = super().submit(params, state)
        self._params[id(fut)] = float(params["r"])
        return fut

    def outcome(self, fut: Any) -> Any:
        r = self._params.pop(id(fut))
        self.runs[r] += 1
        if r in self.lose and self.runs[r] <= self.losses:
            return LostTask("worker gone")
        return super().outcome(fut)


def _run_losing(tmp_path: Path, monkeypatch: Any, lose: set[float], losses: int) -> Any:
    holder: dict[str, LosingExecutor] = {}

    def make(executor: Any, point_fn: Any, context: Any, n_workers: Any, n_chains: int) -> Any:
        holder["ex"] = LosingExecutor(point_fn, context, lose, losses)
        return holder["ex"]

    monkeypatch.setattr(runner_module, "make_executor", make)
    run_sweep(logistic_point, toy_chains(), tmp_path / "s", context={}, context_hash=HASH,
              executor="serial", progress=False)
    return holder["ex"]


def test_lost_points_run_again_and_the_result_is_unchanged(tmp_path: Path,
                                                          monkeypatch: Any) -> None:
    ref = reference(tmp_path)
    r = ref["r"].values
    lose = {float(r[3]), float(r[15])}
    ex = _run_losing(tmp_path, monkeypatch, lose, losses=MAX_RESUBMITS)
    assert all(ex.runs[v] == MAX_RESUBMITS + 1 for v in lose)
    assert_bitwise_equal(collect(tmp_path / "s"), ref)


def test_a_point_lost_too_often_fails_its_chain_only(tmp_path: Path, monkeypatch: Any) -> None:
    r = np.linspace(2.9, 3.95, N_POINTS)
    with pytest.raises(SweepError, match=r"point 3 \(r=.*\) failed, its worker was lost 4 times"
                                         r".*--resume"):
        _run_losing(tmp_path, monkeypatch, {float(r[3])}, losses=MAX_RESUBMITS + 1)
    stored = sorted(int(n[:6]) for n in point_files(tmp_path / "s"))
    assert stored == [0, 1, 2, *range(10, 20)]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_dask_scheduler_fails_fast_and_leaves_no_store(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    (tmp_path / "keep").mkdir()
    (tmp_path / "keep" / "mine.txt").write_text("not the sweep's")
    for store in (tmp_path / "new" / "deeper" / "s", tmp_path / "keep"):
        t0 = time.monotonic()
        with pytest.raises(SweepError, match=r"cannot reach the dask scheduler .* within 0.5 s"):
            run_sweep(logistic_point, toy_chains(), store, context={}, progress=False,
                      executor=f"dask://127.0.0.1:{_free_port()}?timeout=0.5")
        assert time.monotonic() - t0 < 15
    assert not (tmp_path / "new").exists()  # every directory the failed start created is gone
    assert sorted(p.name for p in (tmp_path / "keep").iterdir()) == ["mine.txt"]


def test_a_store_without_points_is_reused(tmp_path: Path) -> None:
    store = tmp_path / "s"
    st_ = PointStore(store)
    st_.prepare()
    st_.write_manifest(sweep_definition(canonical_chains(fresh_chains("r", [3.3])), "old"))
    # neither a different manifest nor a missing --resume blocks it: there is nothing to lose
    res = run_sweep(logistic_point, toy_chains(), store, context={}, context_hash=HASH,
                    executor="serial", progress=False)
    assert res.n_points == N_POINTS and len(res.computed) == N_POINTS


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("dask://", "expected dask://HOST:PORT"),
        ("dask://host", "with a port"),
        ("dask://host:port", "Port could not be cast"),
        ("dask://host:99999", "out of range"),
        ("dask://host:1?timeout=nan", "timeout='nan' must be seconds"),
        ("dask://host:1?timeout=-1", "timeout='-1' must be seconds"),
        ("dask://host:1?worker_timeout=", "worker_timeout='' must be seconds"),
        ("dask://host:1?retries=3", "unknown option 'retries'"),
        ("dask://host:1/path", "expected dask://HOST:PORT"),
        ("spark://host:1", "is unknown"),
    ],
)
def test_bad_executor_names_are_refused_with_the_part_that_is_wrong(name: str,
                                                                    message: str) -> None:
    with pytest.raises(SweepError, match=re.escape(message)):
        executor_kind(name)


def test_executor_name_options() -> None:
    a = parse_dask_address("dask://10.0.0.5:8786?timeout=2.5&worker_timeout=30")
    assert (a.scheduler, a.connect_timeout_s, a.no_worker_timeout_s) == (
        "tcp://10.0.0.5:8786", 2.5, 30.0)
    assert parse_dask_address("dask://[::1]:8786").scheduler == "tcp://[::1]:8786"
    assert parse_dask_address("dask://h:1").connect_timeout_s == DEFAULT_CONNECT_TIMEOUT_S


def test_damaged_store_files_are_named_errors(tmp_path: Path) -> None:
    store = tmp_path / "s"
    kw: dict[str, Any] = {"context": {}, "context_hash": HASH, "executor": "serial",
                          "progress": False}
    run_sweep(logistic_point, toy_chains(), store, **kw)
    (store / "points" / "000004.npz").write_bytes(b"not a zip")
    with pytest.raises(SweepError, match=r"cannot read point file .*000004.npz.*--resume"):
        collect(store)
    (store / "sweep.json").write_text("[1, 2")
    with pytest.raises(SweepError, match=r"cannot read .*sweep.json.*delete"):
        run_sweep(logistic_point, toy_chains(), store, resume=True, **kw)
    (store / "sweep.json").write_text("[]")
    with pytest.raises(SweepError, match=r"is not a sweep manifest"):
        collect(store)


def test_a_cluster_without_workers_ends_the_sweep_after_its_worker_timeout(
    tmp_path: Path,
) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=logging.ERROR) as cluster:
        address = "dask://" + cluster.scheduler_address.removeprefix("tcp://")
        t0 = time.monotonic()
        with pytest.raises(SweepError, match=r"has had no worker for 1 s.*--resume"):
            run_sweep(logistic_point, toy_chains(), tmp_path / "s", context={},
                      executor=f"{address}?worker_timeout=1", progress=False)
        assert time.monotonic() - t0 < 20
    assert not (tmp_path / "s").exists()
