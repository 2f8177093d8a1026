"""The driver of a sweep: :func:`run_sweep`.

**One task per point; the parent chains them and is the only writer.** Every executor gets one
task per point; when a point finishes, the parent writes it and submits the next point of the
same chain with that point's ``final_state``. The alternative (one task per chain whose worker
writes its points itself) was rejected because

* a point is on disk exactly when the parent has written it, so after a ``SIGKILL`` of the
  parent nothing else writes to the store and nothing races the resumed run (local workers
  also watch the parent and exit as soon as it is gone);
* the store only has to be visible to the client process, so a dask cluster needs no shared
  filesystem, and the worker side is a plain function call;
* progress comes straight from the futures, identically for every executor.

The price is one round trip through the parent per point (a few milliseconds plus the size of
the point's arrays), negligible against points that integrate hundreds of forcing periods.

**Failures.** A point function should report physical trouble (divergence, solver failure) in
``attrs`` and return normally. An exception ends only its own chain (the next point would need
its final state); the other chains run to their end, and then :class:`SweepError` is raised
with the exception as its cause. Everything finished is stored, so a fixed rerun with
``resume=True`` picks up where each chain stopped.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from .chains import Point, canonical_chains
from .collect import collect
from .errors import SweepError
from .executors import Executor, PointFn, make_executor
from .store import (
    PointStore,
    StoredPoint,
    checked_result,
    describe_mismatch,
    hash_context,
    resume_plan,
    sweep_definition,
)

if TYPE_CHECKING:
    import distributed
    import xarray as xr

__all__ = ["SweepResult", "run_sweep"]


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`."""

    store: Path
    n_points: int
    n_already_done: int  # finished before this call (resume)
    computed: list[int]  # indices computed by this call, in the order they finished
    elapsed_s: float

    def dataset(self) -> xr.Dataset:
        return collect(self.store)


def _drive(
    executor: Executor,
    store: PointStore,
    chains: list[list[Point]],
    tasks: list[tuple[int, int, np.ndarray | None]],
    bar: tqdm,
    computed: list[int],
) -> None:
    pending: dict[Any, tuple[int, int]] = {}

    def submit(cid: int, pos: int, state: np.ndarray | None) -> None:
        pending[executor.submit(dict(chains[cid][pos].params), state)] = (cid, pos)

    for cid, pos, state in tasks:
        submit(cid, pos, state)
    failures: list[tuple[int, BaseException]] = []
    while pending:
        done = executor.wait_any(list(pending))
        for fut in sorted(done, key=lambda f: chains[pending[f][0]][pending[f][1]].index):
            cid, pos = pending.pop(fut)
            point = chains[cid][pos]
            # .exception() rather than .result(): a broken pool hands one exception object to
            # every future, and re-raising it each time would pile up its traceback.
            exc = fut.exception()
            if exc is None:
                try:
                    result = checked_result(fut.result())
                except (TypeError, ValueError) as bad:
                    exc = bad
            if exc is not None:
                failures.append((point.index, exc))
                continue
            store.write_point(StoredPoint(point.index, cid, pos, dict(point.params), result))
            computed.append(point.index)
            bar.update(1)
            # A failed point ends its own chain only (its successors need its final state); the
            # other chains run to their end, so one bad point does not waste a night's sweep.
            if pos + 1 < len(chains[cid]):
                submit(cid, pos + 1, result.final_state)
    if failures:
        index, exc = failures[0]
        raise SweepError(
            f"point {index} failed ({len(failures)} failure(s)): {exc!r}; the finished points "
            "are stored, rerun with resume=True to continue"
        ) from exc


def run_sweep(
    point_fn: PointFn,
    chains: Sequence[Sequence[Point]],
    store: str | os.PathLike[str],
    *,
    context: Any = None,
    context_hash: str | None = None,
    executor: str | distributed.Client = "local",
    n_workers: int | None = None,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    desc: str = "sweep",
) -> SweepResult:
    """Run ``point_fn`` over every point of ``chains``, writing each finished point to ``store``.

    ``point_fn(params, initial_state, context) -> PointResult`` is a pure, picklable,
    module-level callable; ``initial_state`` is ``None`` for the first point of a chain, and
    ``context`` is one picklable object shared by all points (e.g. the scenario).

    ``executor``: ``"local"`` (process pool, ``n_workers`` default: usable CPUs, capped at the
    number of chains), ``"serial"``, ``"dask://HOST:PORT"`` or a ``distributed.Client``
    (``n_workers`` is then the cluster's business). ``context_hash`` identifies ``context`` in the
    manifest (default :func:`.store.hash_context`). ``resume=True`` continues the sweep in
    ``store`` (or starts it if the store is empty) and raises :class:`SweepError` if its manifest
    differs from this request; without it an existing sweep in ``store`` is an error unless
    ``overwrite=True`` discards it. The progress bar (labelled ``desc``) counts points already
    finished as done.
    """
    t0 = time.perf_counter()
    canon = canonical_chains(chains)
    if context_hash is None:
        context_hash = hash_context(context)
    definition = sweep_definition(canon, context_hash)
    st = PointStore(store)
    n_points = sum(len(c) for c in canon)
    computed: list[int] = []
    with st.lock():
        manifest = st.read_manifest()
        if resume and manifest is not None:
            if manifest != definition:
                raise SweepError(
                    f"cannot resume {st.root}: the stored sweep differs from this request "
                    f"({describe_mismatch(manifest, definition)})"
                )
        elif st.exists():
            if resume:
                raise SweepError(f"cannot resume {st.root}: points are stored but no manifest")
            if not overwrite:
                raise SweepError(
                    f"{st.root} already holds a sweep; pass resume=True to continue it or "
                    "overwrite=True to discard it"
                )
            st.clear()
        st.prepare()
        if manifest is None or not resume:
            st.write_manifest(definition)
        finished = st.finished()
        stray = finished - {p.index for c in canon for p in c}
        if stray:
            raise SweepError(f"{st.root} holds points {sorted(stray)[:5]} not in this sweep")
        tasks = resume_plan(st, canon, finished)
        n_done = len(finished)
        with tqdm(
            total=n_points, initial=n_done, unit="pt", desc=desc, disable=not progress
        ) as bar:
            if tasks:
                pool = make_executor(executor, point_fn, context, n_workers, len(tasks))
                ok = False
                try:
                    _drive(pool, st, canon, tasks, bar, computed)
                    ok = True
                finally:
                    pool.shutdown(cancel=not ok)
    return SweepResult(st.root, n_points, n_done, computed, time.perf_counter() - t0)
