"""Where the points of a sweep run: in this process, in a local process pool, on a dask cluster.

Every executor takes one task per point (``submit(params, state)``) and hands back futures; the
driver (:mod:`.runner`) waits on them and chains the next point of a chain.

``"local"`` is a :class:`concurrent.futures.ProcessPoolExecutor` on the ``forkserver`` start
method (``spawn`` where there is none): ``fork`` is unsafe here because the parent runs threads
(tqdm's monitor, dask's event loop, BLAS/numba pools) whose locks a forked child may inherit
held; CPython 3.12 warns about exactly this and 3.14 switched its default to ``forkserver``.
The context is sent once per worker through the pool initializer. ``"serial"`` runs in-process
(debugging, tests). ``"dask://HOST:PORT"`` connects a :class:`distributed.Client`; an existing
``Client`` (e.g. on a ``LocalCluster``) may be passed instead. The context is scattered to the
dask workers once; the workers must be able to import the point function's module (same
environment), but need no access to the store.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import multiprocessing.connection
import os
import pickle
import threading
from collections.abc import Callable, Collection
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .chains import ParamValue
from .errors import SweepError
from .store import PointResult

if TYPE_CHECKING:
    import distributed

__all__ = [
    "DaskExecutor",
    "Executor",
    "PointFn",
    "ProcessExecutor",
    "SerialExecutor",
    "executor_kind",
    "make_executor",
    "usable_cpus",
]

PointFn = Callable[[dict[str, ParamValue], np.ndarray | None, Any], PointResult]


class Executor(Protocol):
    """Runs point tasks and reports which finished."""

    def submit(self, params: dict[str, ParamValue], state: np.ndarray | None) -> Any: ...

    def wait_any(self, pending: Collection[Any]) -> set[Any]: ...

    def shutdown(self, cancel: bool) -> None: ...


class SerialExecutor:
    """Runs each point at submission, in-process; futures come back already done."""

    def __init__(self, point_fn: PointFn, context: Any) -> None:
        self._fn, self._context = point_fn, context

    def submit(self, params: dict[str, ParamValue], state: np.ndarray | None) -> cf.Future:
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(self._fn(params, state, self._context))
        except Exception as exc:  # handed to the driver like a remote failure
            fut.set_exception(exc)
        return fut

    def wait_any(self, pending: Collection[Any]) -> set[Any]:
        return set(pending)

    def shutdown(self, cancel: bool) -> None:
        pass


_WORKER_FN: tuple[PointFn, Any] | None = None


def _exit_when_parent_dies(sentinel: int) -> None:
    multiprocessing.connection.wait([sentinel])
    os._exit(1)


def _init_worker(point_fn: PointFn, context: Any) -> None:
    # Runs once per worker process, so the context crosses the process boundary once.
    global _WORKER_FN
    _WORKER_FN = (point_fn, context)
    # A pool worker holds both ends of its task queue, so after a SIGKILL of the parent it
    # never sees EOF and would idle (or finish a long point) forever; the parent's sentinel
    # (stdlib, works for spawn and forkserver) lets it exit at once instead.
    parent = multiprocessing.parent_process()
    if parent is not None and parent.sentinel is not None:
        threading.Thread(
            target=_exit_when_parent_dies, args=(parent.sentinel,), daemon=True
        ).start()


def _run_in_worker(params: dict[str, ParamValue], state: np.ndarray | None) -> PointResult:
    assert _WORKER_FN is not None, "worker not initialised"
    fn, context = _WORKER_FN
    return fn(params, state, context)


def _mp_context() -> multiprocessing.context.BaseContext:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


class ProcessExecutor:
    """A local process pool (``forkserver``); the context reaches each worker once."""

    def __init__(self, point_fn: PointFn, context: Any, n_workers: int) -> None:
        # Fail here with a clear message rather than as a BrokenProcessPool from a worker.
        try:
            pickle.dumps((point_fn, context))
        except Exception as exc:
            raise SweepError(
                "the local executor needs a picklable, module-level point_fn and context "
                f"({exc}); use executor='serial' for closures"
            ) from exc
        self._pool = cf.ProcessPoolExecutor(
            max_workers=n_workers,
            mp_context=_mp_context(),
            initializer=_init_worker,
            initargs=(point_fn, context),
        )

    def submit(self, params: dict[str, ParamValue], state: np.ndarray | None) -> cf.Future:
        return self._pool.submit(_run_in_worker, params, state)

    def wait_any(self, pending: Collection[Any]) -> set[Any]:
        return set(cf.wait(pending, return_when=cf.FIRST_COMPLETED).done)

    def shutdown(self, cancel: bool) -> None:
        # On an error or Ctrl-C do not wait for running points: their results would be dropped.
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


def _call_point(
    point_fn: PointFn, params: dict[str, ParamValue], state: np.ndarray | None, context: Any
) -> PointResult:
    return point_fn(params, state, context)


class DaskExecutor:
    """Tasks on a dask cluster; ``owned``: this executor opened the client and closes it."""

    def __init__(
        self, client: distributed.Client, owned: bool, point_fn: PointFn, context: Any
    ) -> None:
        self._client, self._owned, self._fn = client, owned, point_fn
        # Wrapped in a list because scatter splits a dict/list context into one future per item.
        self._context = client.scatter([context], broadcast=True, hash=False)[0]
        self._futures: set[Any] = set()

    def submit(self, params: dict[str, ParamValue], state: np.ndarray | None) -> Any:
        # pure=False: no need to hash the arguments for a key, each point is submitted once
        fut = self._client.submit(_call_point, self._fn, params, state, self._context, pure=False)
        self._futures.add(fut)
        return fut

    def wait_any(self, pending: Collection[Any]) -> set[Any]:
        import distributed

        done = set(distributed.wait(list(pending), return_when="FIRST_COMPLETED").done)
        self._futures -= done
        return done

    def shutdown(self, cancel: bool) -> None:
        if cancel and self._futures:
            self._client.cancel(list(self._futures))
        self._client.cancel([self._context])
        if self._owned:
            self._client.close()


def usable_cpus() -> int:
    """CPUs this process may run on."""
    # Affinity honours taskset/cgroup CPU pinning where os.cpu_count() would not.
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def executor_kind(name: str) -> str:
    """``"serial"``, ``"local"`` or ``"dask"`` for an executor name (``"dask://HOST:PORT"``);
    :class:`SweepError` for anything else, so a command can refuse it before any work."""
    if name in ("serial", "local"):
        return name
    if name.startswith("dask://"):
        if not name.removeprefix("dask://"):
            raise SweepError("dask executor needs an address: dask://HOST:PORT")
        return "dask"
    raise SweepError(
        f"unknown executor {name!r}; use 'local', 'serial', 'dask://HOST:PORT' "
        "or a distributed.Client"
    )


def make_executor(
    executor: str | distributed.Client,
    point_fn: PointFn,
    context: Any,
    n_workers: int | None,
    n_chains: int,
) -> Executor:
    """The executor named by ``executor`` (``"local"``, ``"serial"``, ``"dask://HOST:PORT"``)
    or one on a given ``distributed.Client``; a local pool gets at most ``n_chains`` workers."""
    if isinstance(executor, str):
        kind = executor_kind(executor)
        if kind == "serial":
            return SerialExecutor(point_fn, context)
        if kind == "local":
            # More workers than runnable chains would only sit idle.
            n = min(n_workers or usable_cpus(), n_chains)
            return ProcessExecutor(point_fn, context, max(n, 1))
        import distributed

        client = distributed.Client("tcp://" + executor.removeprefix("dask://"))
        return DaskExecutor(client, True, point_fn, context)
    try:
        import distributed
    except ImportError:  # pragma: no cover
        distributed = None  # type: ignore[assignment]
    if distributed is not None and isinstance(executor, distributed.Client):
        return DaskExecutor(executor, False, point_fn, context)
    raise SweepError(f"unsupported executor {executor!r}")
