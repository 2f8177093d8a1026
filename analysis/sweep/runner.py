"""The driver of a sweep: :func:`run_sweep`.

**One task per point; the parent chains them and is the only writer.** Every executor gets one
task per point; when a point finishes, the parent submits the next point of the same chain
with that point's ``final_state`` and then writes the finished one. The alternative (one task
per chain whose worker writes its points itself) was rejected because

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
``resume=True`` (``--resume``) picks up where each chain stopped. A lost dask worker is no
failure: its points run again (:class:`.executors.DaskExecutor`). A start that fails before
its first point is stored leaves no store behind that would block the corrected command.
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
from .executors import Executor, LostTask, PointFn, make_executor
from .store import (
    MANIFEST_NAME,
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


MAX_RESUBMITS = 3  # a point whose worker dies more often than this is taken to kill it


def _describe(point: Point) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in sorted(point.params.items()))


def _drive(
    executor: Executor,
    store: PointStore,
    chains: list[list[Point]],
    tasks: list[tuple[int, int, np.ndarray | None]],
    bar: tqdm,
    computed: list[int],
) -> None:
    pending: dict[Any, tuple[int, int, np.ndarray | None]] = {}
    resubmits: dict[int, int] = {}

    def submit(cid: int, pos: int, state: np.ndarray | None) -> None:
        pending[executor.submit(dict(chains[cid][pos].params), state)] = (cid, pos, state)

    for cid, pos, state in tasks:
        submit(cid, pos, state)
    failures: list[tuple[Point, BaseException]] = []
    while pending:
        done = executor.wait_any(list(pending))
        for fut in sorted(done, key=lambda f: chains[pending[f][0]][pending[f][1]].index):
            cid, pos, state = pending.pop(fut)
            point = chains[cid][pos]
            outcome = executor.outcome(fut)
            if isinstance(outcome, LostTask):
                # The point itself did not fail: its worker went away; run it again elsewhere.
                resubmits[point.index] = resubmits.get(point.index, 0) + 1
                if resubmits[point.index] <= MAX_RESUBMITS:
                    submit(cid, pos, state)
                    continue
            if not isinstance(outcome, BaseException):
                try:
                    result = checked_result(outcome)
                except (TypeError, ValueError) as bad:
                    outcome = bad
            if isinstance(outcome, BaseException):
                failures.append((point, outcome))
                continue
            # A failed point ends its own chain only (its successors need its final state); the
            # other chains run to their end, so one bad point does not waste a night's sweep.
            # The successor is submitted before this point is written: the durable write (two
            # fsyncs, a few ms) would otherwise idle the chain's worker at every point. The
            # store still gets a chain's points in order (this loop writes them one by one),
            # and a successor that finishes is only written after this write returned.
            if pos + 1 < len(chains[cid]):
                submit(cid, pos + 1, result.final_state)
            store.write_point(StoredPoint(point.index, cid, pos, dict(point.params), result))
            computed.append(point.index)
            bar.update(1)
    if failures:
        point, exc = failures[0]
        if isinstance(exc, LostTask):
            why = f"its worker was lost {MAX_RESUBMITS + 1} times: {exc}"
        else:
            why = f"{type(exc).__name__}: {exc}"
        raise SweepError(
            f"point {point.index} ({_describe(point)}) failed, {why}"
            + (f" ({len(failures)} points failed)" if len(failures) > 1 else "")
            + f"; the {len(computed)} points finished by this run are stored: fix the cause "
            "and rerun with --resume to continue"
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
    number of chains), ``"serial"``, ``"dask://HOST:PORT[?timeout=S&worker_timeout=S]"`` or a
    ``distributed.Client`` (``n_workers`` is then the cluster's business). ``context_hash``
    identifies ``context`` in the manifest (default :func:`.store.hash_context`).
    ``resume=True`` continues the sweep in ``store`` (or starts it if no point is stored yet)
    and raises :class:`SweepError` if its manifest differs from this request; without it a store
    holding points is an error unless ``overwrite=True`` discards it (a store without points is
    simply reused). If the call fails before any point is stored, the store (and the directories
    it created) are removed. The progress bar (labelled ``desc``) counts points already finished
    as done.
    """
    t0 = time.perf_counter()
    canon = canonical_chains(chains)
    if context_hash is None:
        context_hash = hash_context(context)
    definition = sweep_definition(canon, context_hash)
    st = PointStore(store)
    created = st.missing_dirs()
    n_points = sum(len(c) for c in canon)
    computed: list[int] = []
    with st.lock():
        try:
            n_done = _start(st, canon, definition, resume=resume, overwrite=overwrite)
            tasks = resume_plan(st, canon, st.finished())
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
        except BaseException:
            # A start that failed before its first point (unreachable scheduler, Ctrl-C) must
            # not leave a store that makes the corrected command ask for --resume.
            st.remove_if_empty(created)
            raise
    return SweepResult(st.root, n_points, n_done, computed, time.perf_counter() - t0)


def _start(
    st: PointStore,
    chains: list[list[Point]],
    definition: dict[str, Any],
    *,
    resume: bool,
    overwrite: bool,
) -> int:
    """Make ``st`` ready for ``definition`` (under its lock); the number of points done."""
    finished = st.finished()
    if finished:
        if resume:
            manifest = st.read_manifest()
            if manifest is None:
                raise SweepError(
                    f"cannot --resume {st.root}: it holds points but no {MANIFEST_NAME}; "
                    f"delete {st.root} to start over"
                )
            if manifest != definition:
                raise SweepError(
                    f"cannot --resume {st.root}: the stored sweep differs from this command "
                    f"({describe_mismatch(manifest, definition)}); repeat the stored sweep's "
                    f"options, or delete {st.root} to start over"
                )
            stray = finished - {p.index for c in chains for p in c}
            if stray:
                raise SweepError(
                    f"cannot --resume {st.root}: it holds points {sorted(stray)[:5]} that are "
                    f"not in this sweep; delete {st.root} to start over"
                )
        elif not overwrite:
            raise SweepError(
                f"{st.root} already holds a sweep ({len(finished)} points stored): rerun with "
                f"--resume to continue it, or delete {st.root} to start over"
            )
        else:
            st.clear()
            finished = set()
    # Without stored points a manifest (left by a start that failed) has nothing to protect.
    st.prepare()
    if not finished:
        st.write_manifest(definition)
    return len(finished)
