"""Where the points of a sweep run: in this process, in a local process pool, on a dask cluster.

Every executor takes one task per point (``submit(params, state)``) and hands back futures; the
driver (:mod:`.runner`) waits on them and chains the next point of a chain.

``"local"`` is a :class:`concurrent.futures.ProcessPoolExecutor` on the ``forkserver`` start
method (``spawn`` where there is none): ``fork`` is unsafe here because the parent runs threads
(tqdm's monitor, dask's event loop, BLAS/numba pools) whose locks a forked child may inherit
held; CPython 3.12 warns about exactly this and 3.14 switched its default to ``forkserver``.
The context is sent once per worker through the pool initializer. ``"serial"`` runs in-process
(debugging, tests). ``"dask://HOST:PORT"`` connects a :class:`distributed.Client`; an existing
``Client`` (e.g. on a ``LocalCluster``) may be passed instead; ``?timeout=S`` bounds the
connection (default 5 s), ``?worker_timeout=S`` the wait while the cluster has no worker
(default 60 s). Each dask task carries the context, so a lost worker's points run again
elsewhere (see :class:`DaskExecutor`); the workers must be able to import the point function's
module (same environment), but need no access to the store.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import math
import multiprocessing
import multiprocessing.connection
import os
import pickle
import threading
import time
import urllib.parse
from collections.abc import Callable, Collection
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .chains import ParamValue
from .errors import SweepError
from .store import PointResult

if TYPE_CHECKING:
    import distributed

__all__ = [
    "DaskAddress",
    "DaskExecutor",
    "Executor",
    "LostTask",
    "PointFn",
    "ProcessExecutor",
    "SerialExecutor",
    "executor_kind",
    "make_executor",
    "parse_dask_address",
    "usable_cpus",
]

PointFn = Callable[[dict[str, ParamValue], np.ndarray | None, Any], PointResult]


class Executor(Protocol):
    """Runs point tasks and reports which finished."""

    def submit(self, params: dict[str, ParamValue], state: np.ndarray | None) -> Any: ...

    def wait_any(self, pending: Collection[Any]) -> set[Any]: ...

    def outcome(self, fut: Any) -> Any:
        """A done task's result, or the exception it ended with (returned, not raised: a
        broken pool hands one exception object to every future, and raising it each time
        would pile up its traceback); :class:`LostTask` when the point must run again."""
        ...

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

    def outcome(self, fut: cf.Future) -> Any:
        return _local_outcome(fut)

    def shutdown(self, cancel: bool) -> None:
        pass


def _local_outcome(fut: cf.Future) -> Any:
    exc = fut.exception()
    return exc if exc is not None else fut.result()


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
                f"({exc}); use --executor serial (executor='serial') for closures"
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

    def outcome(self, fut: cf.Future) -> Any:
        return _local_outcome(fut)

    def shutdown(self, cancel: bool) -> None:
        # On an error or Ctrl-C do not wait for running points: their results would be dropped.
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


def _call_point(
    point_fn: PointFn, params: dict[str, ParamValue], state: np.ndarray | None, context: Any
) -> PointResult:
    return point_fn(params, state, context)


DEFAULT_CONNECT_TIMEOUT_S = 5.0  # reaching a scheduler on a LAN takes milliseconds
DEFAULT_NO_WORKER_TIMEOUT_S = 60.0  # a nanny restarts a killed worker within seconds
_POLL_S = 1.0  # how often a wait checks that the cluster is still there


@dataclass(frozen=True)
class DaskAddress:
    """A parsed ``dask://HOST:PORT[?timeout=S&worker_timeout=S]`` executor name.

    ``timeout``: seconds to reach the scheduler (also the reconnect grace after losing it);
    ``worker_timeout``: seconds the sweep waits while the cluster has no worker at all.
    """

    scheduler: str  # tcp://HOST:PORT
    connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S
    no_worker_timeout_s: float = DEFAULT_NO_WORKER_TIMEOUT_S

    @property
    def name(self) -> str:
        return "dask://" + self.scheduler.removeprefix("tcp://")


def _positive_seconds(name: str, key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= 3600):
        raise SweepError(f"--executor {name!r}: {key}={text!r} must be seconds in (0, 3600]")
    return value


def parse_dask_address(name: str) -> DaskAddress:
    """The scheduler address and timeouts of ``dask://HOST:PORT[?timeout=S&worker_timeout=S]``;
    :class:`SweepError` naming the bad part otherwise."""
    split = urllib.parse.urlsplit(name)
    if split.scheme != "dask" or split.path or split.fragment:
        raise SweepError(f"--executor {name!r}: expected dask://HOST:PORT")
    try:
        host, port = split.hostname, split.port
    except ValueError as exc:  # a port that is no integer in 0..65535
        raise SweepError(f"--executor {name!r}: {exc}") from None
    if not host or not port:
        raise SweepError(f"--executor {name!r}: expected dask://HOST:PORT with a port")
    timeouts = {"timeout": DEFAULT_CONNECT_TIMEOUT_S, "worker_timeout": DEFAULT_NO_WORKER_TIMEOUT_S}
    for key, text in urllib.parse.parse_qsl(split.query, keep_blank_values=True):
        if key not in timeouts:
            raise SweepError(
                f"--executor {name!r}: unknown option {key!r} (known: timeout, worker_timeout)"
            )
        timeouts[key] = _positive_seconds(name, key, text)
    netloc = f"[{host}]:{port}" if ":" in host else f"{host}:{port}"
    return DaskAddress(f"tcp://{netloc}", timeouts["timeout"], timeouts["worker_timeout"])


class LostTask(Exception):
    """A point's task was lost with its worker (not a failure of the point): run it again."""


def _connect(address: DaskAddress) -> distributed.Client:
    import distributed

    try:
        return distributed.Client(
            address.scheduler, timeout=address.connect_timeout_s, set_as_default=False
        )
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(
            f"cannot reach the dask scheduler at {address.name} within "
            f"{address.connect_timeout_s:g} s ({type(exc).__name__}); check that it runs "
            "and the address, or raise the limit with ?timeout=SECONDS"
        ) from None


def _silence_distributed_logs() -> dict[str, int]:
    """Mute distributed's loggers (e.g. its reconnect traceback after a lost scheduler); the
    :class:`SweepError` says what happened in one line. Returns the levels to restore."""
    names = ["distributed"] + [
        n for n in logging.root.manager.loggerDict if n.startswith("distributed.")
    ]
    saved = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL + 1)
    return saved


def _restore_logs(saved: dict[str, int]) -> None:
    for n, level in saved.items():
        logging.getLogger(n).setLevel(level)


class DaskExecutor:
    """Tasks on a dask cluster; ``owned``: this executor opened the client and closes it.

    **Surviving a lost worker.** Every task carries the point function and the context as plain
    arguments, so its whole input lives in the scheduler's task spec: whichever workers die,
    the scheduler can run the task again elsewhere. (A scattered context has no spec; once the
    workers holding it are gone the scheduler forgets it and cancels every task that needs it.)
    A context is a scenario of a few kB, so resending it with each task costs next to nothing.
    The scheduler itself reruns tasks whose worker died (up to its ``allowed-failures``, then
    :class:`distributed.KilledWorker`); a task that still comes back killed, cancelled or lost
    while the scheduler is up is resubmitted by the driver (:class:`LostTask`).

    **A lost scheduler or an empty cluster** ends the sweep with :class:`SweepError` within
    bounded time (``connect_timeout_s``, ``no_worker_timeout_s``); the points already written
    stay in the store for ``--resume``.
    """

    def __init__(
        self,
        client: distributed.Client,
        owned: bool,
        point_fn: PointFn,
        context: Any,
        name: str | None = None,
        no_worker_timeout_s: float = DEFAULT_NO_WORKER_TIMEOUT_S,
    ) -> None:
        self._client, self._owned, self._fn, self._context = client, owned, point_fn, context
        self._name = name or f"dask://{client.scheduler.address.removeprefix('tcp://')}"
        self._no_worker_timeout_s = no_worker_timeout_s
        self._no_workers_since: float | None = None
        self._futures: set[Any] = set()
        # Only a client we opened (the CLI's) is quieted; a caller's client keeps its logging.
        self._saved_log_levels = _silence_distributed_logs() if owned else {}

    def _lost_scheduler(self) -> SweepError:
        return SweepError(
            f"lost the connection to the dask scheduler at {self._name}; the finished points "
            "are stored: rerun with --resume to continue (on this or any executor)"
        )

    def submit(self, params: dict[str, ParamValue], state: np.ndarray | None) -> Any:
        if self._client.status != "running":
            raise self._lost_scheduler()
        # pure=False: every submission is a new task, so a resubmitted point never reuses the
        # key of its lost predecessor
        fut = self._client.submit(
            _call_point, self._fn, params, state, self._context, pure=False
        )
        self._futures.add(fut)
        return fut

    def _check_cluster(self) -> None:
        if self._client.status != "running":
            raise self._lost_scheduler()
        try:
            n_workers = len(self._client.nthreads())
        except (OSError, TimeoutError) as exc:
            raise self._lost_scheduler() from exc
        now = time.monotonic()
        if n_workers:
            self._no_workers_since = None
            return
        if self._no_workers_since is None:
            self._no_workers_since = now
        elif now - self._no_workers_since > self._no_worker_timeout_s:
            raise SweepError(
                f"the dask cluster at {self._name} has had no worker for "
                f"{self._no_worker_timeout_s:g} s; the finished points are stored: start "
                "workers and rerun with --resume (or raise the limit with ?worker_timeout=S)"
            )

    def wait_any(self, pending: Collection[Any]) -> set[Any]:
        import distributed

        while True:
            try:
                # as_current: the client is not the process-wide default (set_as_default=False)
                with self._client.as_current():
                    done = distributed.wait(
                        list(pending), timeout=_POLL_S, return_when="FIRST_COMPLETED"
                    ).done
            except TimeoutError:
                self._check_cluster()
                continue
            except cf.CancelledError:
                # wait raises for cancelled futures instead of returning them as done; they
                # are, and outcome() tells a lost worker from a lost scheduler
                done = {f for f in pending if f.done()}
                if not done:
                    self._check_cluster()
                    continue
            self._futures -= set(done)
            return set(done)

    def outcome(self, fut: Any) -> Any:
        from distributed import KilledWorker
        from distributed.client import FutureCancelledError

        status = fut.status
        if status == "error":
            exc = fut.exception()
            if isinstance(exc, KilledWorker):
                return LostTask(f"its workers died ({exc})")
            return exc
        try:
            return fut.result()
        except FutureCancelledError as exc:
            if exc.reason == "scheduler-connection-lost" or self._client.status != "running":
                raise self._lost_scheduler() from None
            return LostTask(f"cancelled by the scheduler ({exc.reason})")
        except Exception as exc:  # the task ran; fetching its result failed with its worker
            if self._client.status != "running":
                raise self._lost_scheduler() from None
            return LostTask(f"its result was lost ({type(exc).__name__}: {exc})")

    def shutdown(self, cancel: bool) -> None:
        running = self._client.status == "running"
        # Nothing to tell a scheduler that is gone; each call would wait for its timeout.
        if cancel and self._futures and running:
            with contextlib.suppress(Exception):
                self._client.cancel(list(self._futures))
        self._futures.clear()
        if self._owned:
            with contextlib.suppress(Exception):
                self._client.close(timeout=DEFAULT_CONNECT_TIMEOUT_S if running else _POLL_S)
        _restore_logs(self._saved_log_levels)


def usable_cpus() -> int:
    """CPUs this process may run on."""
    # Affinity honours taskset/cgroup CPU pinning where os.cpu_count() would not.
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def executor_kind(name: str) -> str:
    """``"serial"``, ``"local"`` or ``"dask"`` for an executor name
    (``"dask://HOST:PORT[?timeout=S&worker_timeout=S]"``); :class:`SweepError` for anything
    else, so a command can refuse it before any work."""
    if name in ("serial", "local"):
        return name
    if name.startswith("dask://"):
        parse_dask_address(name)
        return "dask"
    raise SweepError(
        f"--executor {name!r} is unknown; use local, serial or dask://HOST:PORT"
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
        address = parse_dask_address(executor)
        return DaskExecutor(
            _connect(address), True, point_fn, context, address.name, address.no_worker_timeout_s
        )
    try:
        import distributed
    except ImportError:  # pragma: no cover
        distributed = None  # type: ignore[assignment]
    if distributed is not None and isinstance(executor, distributed.Client):
        return DaskExecutor(executor, False, point_fn, context)
    raise SweepError(f"unsupported executor {executor!r}")
