"""Parameter sweeps: chains of points, executors, an atomic per-point store, and resume.

This module is generic: it knows nothing about the pendulum. A sweep is a list of *chains*; a
chain is an ordered list of :class:`Point` (parameter values plus the point's integer index in
the sweep). Chains run in parallel; the points of one chain run in order, each starting from
the ``final_state`` of the previous one. That one structure covers

* orbit-diagram continuation: one chain per direction (:func:`continuation_chains`),
* fresh starts: one chain per point (:func:`fresh_chains`),
* two-parameter maps: one chain per row (:func:`grid_chains`).

The point function is a pure, picklable, module-level callable
``point_fn(params, initial_state, context) -> PointResult``; ``initial_state`` is ``None`` for
the first point of a chain, and ``context`` is one picklable object shared by all points (e.g.
the scenario).

Design choices
--------------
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

**Atomic per-point files.** Each finished point is ``points/NNNNNN.npz`` (data, attrs, dims,
params, final state), written to a temporary file in the same directory, fsync'ed, moved into
place with :func:`os.replace` and followed by an fsync of the directory, so a crash leaves
either the whole point or nothing; temporary files are never listed as points and are removed
on the next run. ``sweep.json`` (the manifest) records the chains, parameter names and a hash
of the context; a resume whose request differs from it raises :class:`SweepError`.

**Resume.** Points of a chain finish in order, so the finished points of a chain are a prefix;
each chain restarts after its last finished point from that point's stored ``final_state``
(``.npz`` round-trips it bit for bit, so a resumed sweep equals an uninterrupted one exactly).
Finished points are never recomputed.

**Executors.** ``"local"`` is a :class:`concurrent.futures.ProcessPoolExecutor` on the
``forkserver`` start method (``spawn`` where there is none): ``fork`` is unsafe here because the
parent runs threads (tqdm's monitor, dask's event loop, BLAS/numba pools) whose locks a forked
child may inherit held; CPython 3.12 warns about exactly this and 3.14 switched its default to
``forkserver``. The context is sent once per worker through the pool initializer. ``"serial"``
runs in-process (debugging, tests). ``"dask://HOST:PORT"`` connects a
:class:`distributed.Client`; an existing ``Client`` (e.g. on a ``LocalCluster``) may be passed
instead. The context is scattered to the dask workers once; the workers must be able to import
the point function's module (same environment), but need no access to the store.

**Failures.** A point function should report physical trouble (divergence, solver failure) in
``attrs`` and return normally. An exception ends only its own chain (the next point would need
its final state); the other chains run to their end, and then :class:`SweepError` is raised
with the exception as its cause. Everything finished is stored, so a fixed rerun with
``resume=True`` picks up where each chain stopped.

**Chunked continuation** (:func:`split_chain`): a continuation chain is inherently serial, so a
250-value up/down diagram keeps at most two cores busy. Splitting each direction into chunks
that each continue from their own (fresh) start uses more cores, at the cost of a new transient
and possibly a different attractor branch at every chunk boundary — which is where hysteresis
shows, so use it for throughput, not to locate the edges of a hysteresis loop.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import hashlib
import json
import multiprocessing
import multiprocessing.connection
import os
import pickle
import re
import tempfile
import threading
import time
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Protocol, TypeVar

import numpy as np
from tqdm import tqdm

from pendulab.errors import UserError

if TYPE_CHECKING:
    import distributed
    import xarray as xr

try:  # fcntl is POSIX-only; without it the store simply is not locked
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "Point",
    "PointResult",
    "StoredPoint",
    "SweepError",
    "SweepResult",
    "collect",
    "continuation_chains",
    "fresh_chains",
    "grid_chains",
    "hash_context",
    "load_point",
    "make_chains",
    "run_sweep",
    "split_chain",
]

ParamValue = str | int | float | bool
AttrValue = str | int | float | bool

STORE_FORMAT = 1
MANIFEST_NAME = "sweep.json"
POINTS_DIR = "points"
LOCK_NAME = ".lock"
_POINT_RE = re.compile(r"^(\d+)\.npz$")
_TMP_SUFFIX = ".tmp"
_META_KEY = "__meta__"
_STATE_KEY = "__final_state__"
_DATA_PREFIX = "data."
_RESERVED = frozenset({"point", "chain", "step", "final_state"})  # coordinates made by collect

T = TypeVar("T")


class SweepError(UserError):
    """A sweep cannot start, resume or finish (bad definition, store mismatch, failed point)."""


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its index in the sweep and its parameter values."""

    index: int
    params: Mapping[str, ParamValue]


@dataclass
class PointResult:
    """What a point function returns.

    ``data`` holds arrays of any shape (stroboscopic samples, exponents, ...); they may differ in
    length from point to point (``collect`` pads them). ``attrs`` holds scalars (status, counts).
    ``final_state`` is handed to the next point of the chain (``None``: the next one starts
    fresh). ``dims`` optionally names the axes of a data array (default ``{key}_dim_{j}``).
    """

    data: dict[str, np.ndarray] = field(default_factory=dict)
    attrs: dict[str, AttrValue] = field(default_factory=dict)
    final_state: np.ndarray | None = None
    dims: dict[str, tuple[str, ...]] = field(default_factory=dict)


PointFn = Callable[[dict[str, ParamValue], np.ndarray | None, Any], PointResult]


@dataclass(frozen=True)
class StoredPoint:
    """A finished point as stored: where it sits in the sweep, its parameters and result."""

    index: int
    chain: int
    step: int
    params: dict[str, ParamValue]
    result: PointResult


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


# --------------------------------------------------------------------------- chain builders


def make_chains(
    groups: Sequence[Sequence[Mapping[str, ParamValue]]], *, start: int = 0
) -> list[list[Point]]:
    """Turn parameter dicts grouped into chains into Points numbered consecutively from ``start``.

    Numbering runs chain by chain, so the sweep index of a point is stable for a given grouping.
    """
    chains: list[list[Point]] = []
    index = start
    for group in groups:
        chain = []
        for params in group:
            chain.append(Point(index, dict(params)))
            index += 1
        chains.append(chain)
    return chains


def split_chain(values: Sequence[T] | np.ndarray, n_chunks: int) -> list[list[T]]:
    """Split ``values`` into at most ``n_chunks`` contiguous, near-equal, non-empty chunks.

    Each chunk becomes its own continuation chain starting fresh, so more cores work at once;
    the trade-off is a new transient (and maybe another attractor branch) at each chunk start,
    see the module docstring.
    """
    if n_chunks < 1:
        raise ValueError(f"n_chunks must be >= 1, got {n_chunks}")
    items = list(values)
    bounds = np.array_split(np.arange(len(items)), min(n_chunks, max(len(items), 1)))
    return [[items[i] for i in b] for b in bounds if len(b)]


def continuation_chains(
    name: str,
    values: Sequence[ParamValue] | np.ndarray,
    *,
    both_directions: bool = True,
    n_chunks: int = 1,
    fixed: Mapping[str, ParamValue] | None = None,
) -> list[list[Point]]:
    """Continuation over ``values`` of parameter ``name``: an "up" pass in the given order and
    (``both_directions``) a "down" pass in reverse, each split into ``n_chunks`` chains.

    Up chains come first, so indices ``0 .. len(values)-1`` are the up pass.
    """
    fixed = dict(fixed or {})
    items = list(values)
    passes = [items, items[::-1]] if both_directions else [items]
    groups = [
        [{**fixed, name: v} for v in chunk]
        for seq in passes
        for chunk in split_chain(seq, n_chunks)
    ]
    return make_chains(groups)


def fresh_chains(
    name: str,
    values: Sequence[ParamValue] | np.ndarray,
    *,
    fixed: Mapping[str, ParamValue] | None = None,
) -> list[list[Point]]:
    """Fresh starts: one chain per value, so every point starts from ``initial_state=None``."""
    fixed = dict(fixed or {})
    return make_chains([[{**fixed, name: v}] for v in values])


def grid_chains(
    row_name: str,
    row_values: Sequence[ParamValue] | np.ndarray,
    col_name: str,
    col_values: Sequence[ParamValue] | np.ndarray,
    *,
    fixed: Mapping[str, ParamValue] | None = None,
) -> list[list[Point]]:
    """Two-parameter map: one chain per row value, continuing along ``col_values``."""
    fixed = dict(fixed or {})
    return make_chains(
        [[{**fixed, row_name: r, col_name: c} for c in col_values] for r in row_values]
    )


# --------------------------------------------------------------------------- hashing / json


def _json_default(obj: Any) -> Any:
    # numpy scalars reach us from np.linspace & co; .item() gives the exact Python value
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


def hash_context(context: Any) -> str | None:
    """Default fingerprint of a context for the manifest (``None`` for ``None``).

    Canonical JSON where possible (stable across processes and Python versions), else pickle
    (stable only for the same code and versions). A false mismatch only makes a resume refuse,
    never silently mix results; callers with a better identity (e.g. the hash of a scenario
    file) should pass ``context_hash=`` to :func:`run_sweep`.
    """
    if context is None:
        return None
    try:
        payload = json.dumps(context, sort_keys=True, default=_json_default).encode()
        kind = "json"
    except (TypeError, ValueError):
        payload = pickle.dumps(context, protocol=4)
        kind = "pickle"
    return f"{kind}-sha256:{hashlib.sha256(payload).hexdigest()}"


def _canonical(obj: Any) -> Any:
    # A JSON round trip gives the values exactly as a resumed run will read them back from the
    # manifest, so fresh and resumed runs hand identical Python objects to the point function.
    return json.loads(json.dumps(obj, default=_json_default))


# --------------------------------------------------------------------------- store


def _fsync_dir(path: Path) -> None:
    # Makes the rename itself durable; some platforms cannot open a directory, then we skip.
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def _atomic_write(path: Path, write: Callable[[IO[bytes]], None]) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=_TMP_SUFFIX, dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


class _Store:
    """Directory layout: ``sweep.json``, ``points/NNNNNN.npz``, ``.lock``."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self.manifest_path = self.root / MANIFEST_NAME
        self.points_dir = self.root / POINTS_DIR

    def point_path(self, index: int) -> Path:
        return self.points_dir / f"{index:06d}.npz"

    def exists(self) -> bool:
        return self.manifest_path.exists() or (
            self.points_dir.is_dir() and any(self.points_dir.iterdir())
        )

    def finished(self) -> set[int]:
        if not self.points_dir.is_dir():
            return set()
        out = set()
        for entry in os.scandir(self.points_dir):
            m = _POINT_RE.match(entry.name)
            if m:
                out.add(int(m.group(1)))
        return out

    def read_manifest(self) -> dict[str, Any] | None:
        try:
            return json.loads(self.manifest_path.read_text())
        except FileNotFoundError:
            return None

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        text = json.dumps(manifest, indent=1).encode()
        _atomic_write(self.manifest_path, lambda fh: fh.write(text))

    def prepare(self) -> None:
        self.points_dir.mkdir(parents=True, exist_ok=True)
        # Leftovers of a write interrupted by a crash; we hold the lock, so none is in flight.
        for entry in os.scandir(self.points_dir):
            if entry.name.startswith(".") and entry.name.endswith(_TMP_SUFFIX):
                os.unlink(entry.path)

    def clear(self) -> None:
        if self.points_dir.is_dir():
            for entry in os.scandir(self.points_dir):
                if _POINT_RE.match(entry.name) or entry.name.endswith(_TMP_SUFFIX):
                    os.unlink(entry.path)
        with contextlib.suppress(FileNotFoundError):
            self.manifest_path.unlink()

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Exclusive lock so two sweeps never write one store; the OS drops it on SIGKILL."""
        self.root.mkdir(parents=True, exist_ok=True)
        if fcntl is None:  # pragma: no cover
            yield
            return
        with open(self.root / LOCK_NAME, "a") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError as exc:
                raise SweepError(f"another sweep is running on {self.root}") from exc
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def write_point(self, point: StoredPoint) -> None:
        res = point.result
        meta = {
            "format": STORE_FORMAT,
            "index": point.index,
            "chain": point.chain,
            "step": point.step,
            "params": point.params,
            "attrs": res.attrs,
            "dims": {k: list(v) for k, v in res.dims.items()},
        }
        arrays: dict[str, np.ndarray] = {_META_KEY: np.array(json.dumps(meta))}
        arrays.update({_DATA_PREFIX + k: v for k, v in res.data.items()})
        if res.final_state is not None:
            arrays[_STATE_KEY] = res.final_state
        _atomic_write(self.point_path(point.index), lambda fh: np.savez(fh, **arrays))

    def read_point(self, index: int) -> StoredPoint:
        path = self.point_path(index)
        try:
            with np.load(path, allow_pickle=False) as npz:
                meta = json.loads(str(npz[_META_KEY][()]))
                data = {
                    k[len(_DATA_PREFIX) :]: npz[k] for k in npz.files if k.startswith(_DATA_PREFIX)
                }
                state = npz[_STATE_KEY] if _STATE_KEY in npz.files else None
        except (OSError, ValueError, KeyError) as exc:
            raise SweepError(
                f"cannot read point file {path}: {exc}; delete it to recompute"
            ) from exc
        if meta.get("index") != index:
            raise SweepError(f"{path} holds point {meta.get('index')}, not {index}")
        result = PointResult(
            data=data,
            attrs=meta["attrs"],
            final_state=state,
            dims={k: tuple(v) for k, v in meta["dims"].items()},
        )
        return StoredPoint(index, meta["chain"], meta["step"], meta["params"], result)


def load_point(store: str | os.PathLike[str], index: int) -> StoredPoint:
    """Read one finished point back from a store."""
    return _Store(store).read_point(index)


# --------------------------------------------------------------------------- validation


def _validate_chains(chains: Sequence[Sequence[Point]]) -> list[list[Point]]:
    if not chains:
        raise SweepError("a sweep needs at least one chain")
    out: list[list[Point]] = []
    seen: set[int] = set()
    names: set[str] | None = None
    for cid, chain in enumerate(chains):
        if not chain:
            raise SweepError(f"chain {cid} is empty")
        canon = []
        for p in chain:
            if not isinstance(p, Point):
                raise SweepError(f"chain {cid} holds {type(p).__name__}, expected Point")
            if not isinstance(p.index, int | np.integer) or p.index < 0:
                raise SweepError(f"point index must be a non-negative int, got {p.index!r}")
            if p.index in seen:
                raise SweepError(f"point index {p.index} appears twice")
            seen.add(int(p.index))
            try:
                params = _canonical(dict(p.params))
            except TypeError as exc:
                raise SweepError(f"point {p.index}: {exc}") from exc
            for k, v in params.items():
                if not isinstance(v, str | int | float | bool):
                    raise SweepError(f"point {p.index}: parameter {k!r}={v!r} is not a scalar")
            if names is None:
                names = set(params)
                if names & _RESERVED:
                    raise SweepError(f"parameter names {sorted(names & _RESERVED)} are reserved")
            elif set(params) != names:
                raise SweepError(
                    f"point {p.index} has parameters {sorted(params)}, others {sorted(names)}"
                )
            canon.append(Point(int(p.index), params))
        out.append(canon)
    return out


def _definition(chains: list[list[Point]], context_hash: str | None) -> dict[str, Any]:
    return {
        "format": STORE_FORMAT,
        "param_names": sorted(chains[0][0].params),
        "context_hash": context_hash,
        "chains": [[{"index": p.index, "params": dict(p.params)} for p in c] for c in chains],
    }


def _describe_mismatch(old: dict[str, Any], new: dict[str, Any]) -> str:
    for key in ("format", "param_names", "context_hash"):
        if old.get(key) != new.get(key):
            return f"{key}: stored {old.get(key)!r}, requested {new.get(key)!r}"
    oc, nc = old.get("chains", []), new.get("chains", [])
    if len(oc) != len(nc):
        return f"number of chains: stored {len(oc)}, requested {len(nc)}"
    for cid, (a, b) in enumerate(zip(oc, nc)):
        if len(a) != len(b):
            return f"chain {cid} length: stored {len(a)}, requested {len(b)}"
        for pa, pb in zip(a, b):
            if pa != pb:
                return f"chain {cid}: stored point {pa}, requested {pb}"
    return "unknown difference"


def _check_result(res: Any) -> PointResult:
    if not isinstance(res, PointResult):
        raise TypeError(f"point function returned {type(res).__name__}, expected PointResult")
    data = {}
    for k, v in res.data.items():
        if not isinstance(k, str) or not k or "/" in k:
            raise ValueError(f"bad data key {k!r}")
        arr = np.asarray(v)
        if arr.dtype.hasobject:
            # object arrays would need pickle to load, which the store refuses on purpose
            raise TypeError(f"data {k!r} has object dtype")
        data[k] = arr
    attrs: dict[str, AttrValue] = {}
    for k, v in res.attrs.items():
        v = v.item() if isinstance(v, np.generic) else v
        if not isinstance(v, str | int | float | bool):
            raise TypeError(f"attr {k!r}={v!r} is not a str/int/float/bool")
        attrs[k] = v
    dims = {}
    for k, d in res.dims.items():
        if k not in data or len(d) != data[k].ndim:
            raise ValueError(f"dims {d!r} do not fit data {k!r}")
        dims[k] = tuple(str(x) for x in d)
    state = None if res.final_state is None else np.asarray(res.final_state)
    if state is not None and state.dtype.hasobject:
        raise TypeError("final_state has object dtype")
    return PointResult(data=data, attrs=attrs, final_state=state, dims=dims)


# --------------------------------------------------------------------------- executors


class _Backend(Protocol):
    def submit(self, params: dict[str, ParamValue], state: np.ndarray | None) -> Any: ...

    def wait_any(self, pending: Collection[Any]) -> set[Any]: ...

    def shutdown(self, cancel: bool) -> None: ...


class _SerialBackend:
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


class _ProcessBackend:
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


class _DaskBackend:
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


def _default_workers() -> int:
    # Affinity honours taskset/cgroup CPU pinning where os.cpu_count() would not.
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _make_backend(
    executor: str | distributed.Client,
    point_fn: PointFn,
    context: Any,
    n_workers: int | None,
    n_chains: int,
) -> _Backend:
    if isinstance(executor, str):
        if executor == "serial":
            return _SerialBackend(point_fn, context)
        if executor == "local":
            # More workers than runnable chains would only sit idle.
            n = min(n_workers or _default_workers(), n_chains)
            return _ProcessBackend(point_fn, context, max(n, 1))
        if executor.startswith("dask://"):
            import distributed

            address = executor.removeprefix("dask://")
            if not address:
                raise SweepError("dask executor needs an address: dask://HOST:PORT")
            client = distributed.Client(f"tcp://{address}")
            return _DaskBackend(client, True, point_fn, context)
        raise SweepError(
            f"unknown executor {executor!r}; use 'local', 'serial', 'dask://HOST:PORT' "
            "or a distributed.Client"
        )
    try:
        import distributed
    except ImportError:  # pragma: no cover
        distributed = None  # type: ignore[assignment]
    if distributed is not None and isinstance(executor, distributed.Client):
        return _DaskBackend(executor, False, point_fn, context)
    raise SweepError(f"unsupported executor {executor!r}")


# --------------------------------------------------------------------------- driver


def _plan(
    store: _Store, chains: list[list[Point]], finished: set[int]
) -> list[tuple[int, int, np.ndarray | None]]:
    """For each unfinished chain: (chain id, first position to run, state to start from)."""
    tasks = []
    for cid, chain in enumerate(chains):
        done = [p.index in finished for p in chain]
        last = max((i for i, d in enumerate(done) if d), default=-1)
        if not all(done[: last + 1]):
            gap = chain[done.index(False)].index
            raise SweepError(
                f"chain {cid}: point {gap} is missing although a later point is stored; "
                "the store was edited by hand"
            )
        if last == len(chain) - 1:
            continue
        state = store.read_point(chain[last].index).result.final_state if last >= 0 else None
        tasks.append((cid, last + 1, state))
    return tasks


def _drive(
    backend: _Backend,
    store: _Store,
    chains: list[list[Point]],
    tasks: list[tuple[int, int, np.ndarray | None]],
    bar: tqdm,
    computed: list[int],
) -> None:
    pending: dict[Any, tuple[int, int]] = {}

    def submit(cid: int, pos: int, state: np.ndarray | None) -> None:
        pending[backend.submit(dict(chains[cid][pos].params), state)] = (cid, pos)

    for cid, pos, state in tasks:
        submit(cid, pos, state)
    failures: list[tuple[int, BaseException]] = []
    while pending:
        done = backend.wait_any(list(pending))
        for fut in sorted(done, key=lambda f: chains[pending[f][0]][pending[f][1]].index):
            cid, pos = pending.pop(fut)
            point = chains[cid][pos]
            # .exception() rather than .result(): a broken pool hands one exception object to
            # every future, and re-raising it each time would pile up its traceback.
            exc = fut.exception()
            if exc is None:
                try:
                    result = _check_result(fut.result())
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
) -> SweepResult:
    """Run ``point_fn`` over every point of ``chains``, writing each finished point to ``store``.

    ``executor``: ``"local"`` (process pool, ``n_workers`` default: usable CPUs, capped at the
    number of chains), ``"serial"``, ``"dask://HOST:PORT"`` or a ``distributed.Client``
    (``n_workers`` is then the cluster's business). ``context_hash`` identifies ``context`` in the
    manifest (default :func:`hash_context`). ``resume=True`` continues the sweep in ``store``
    (or starts it if the store is empty) and raises :class:`SweepError` if its manifest differs
    from this request; without it an existing sweep in ``store`` is an error unless
    ``overwrite=True`` discards it. The progress bar counts points already finished as done.
    """
    t0 = time.perf_counter()
    canon = _validate_chains(chains)
    if context_hash is None:
        context_hash = hash_context(context)
    definition = _definition(canon, context_hash)
    st = _Store(store)
    n_points = sum(len(c) for c in canon)
    computed: list[int] = []
    with st.lock():
        manifest = st.read_manifest()
        if resume and manifest is not None:
            if manifest != definition:
                raise SweepError(
                    f"cannot resume {st.root}: the stored sweep differs from this request "
                    f"({_describe_mismatch(manifest, definition)})"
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
        tasks = _plan(st, canon, finished)
        n_done = len(finished)
        with tqdm(
            total=n_points, initial=n_done, unit="pt", desc="sweep", disable=not progress
        ) as bar:
            if tasks:
                backend = _make_backend(executor, point_fn, context, n_workers, len(tasks))
                ok = False
                try:
                    _drive(backend, st, canon, tasks, bar, computed)
                    ok = True
                finally:
                    backend.shutdown(cancel=not ok)
    return SweepResult(st.root, n_points, n_done, computed, time.perf_counter() - t0)


# --------------------------------------------------------------------------- collect


def _stack(
    arrays: list[np.ndarray | None], name: str
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Stack per-point arrays along a new first axis, padding ragged ones with NaN.

    Returns (stacked, count along the array's first axis or None for scalars, full shapes or
    None when only the first axis is ragged).
    """
    present = [a for a in arrays if a is not None]
    ndims = {a.ndim for a in present}
    if len(ndims) != 1:
        raise SweepError(f"data {name!r} has different numbers of dimensions across points")
    ndim = ndims.pop()
    shapes = {a.shape for a in present}
    if len(shapes) == 1 and len(present) == len(arrays):
        return np.stack(present), None, None
    dtype = np.result_type(*present)
    if dtype.kind not in "fc":
        if dtype.kind not in "biu":
            raise SweepError(f"data {name!r} is ragged or missing somewhere and not numeric")
        dtype = np.dtype(np.float64)  # NaN padding needs a float
    full = tuple(max(s[j] for s in shapes) for j in range(ndim))
    out = np.full((len(arrays), *full), np.nan, dtype=dtype)
    shape_arr = np.zeros((len(arrays), ndim), dtype=np.int64)
    for i, a in enumerate(arrays):
        if a is not None:
            out[(i, *(slice(0, n) for n in a.shape))] = a
            shape_arr[i] = a.shape
    if ndim == 0:
        return out, None, None
    trailing_ragged = len({s[1:] for s in shapes}) > 1
    return out, shape_arr[:, 0], (shape_arr if trailing_ragged else None)


def _attr_column(values: list[AttrValue | None]) -> np.ndarray:
    present = [v for v in values if v is not None]
    if any(isinstance(v, str) for v in present):
        return np.array(["" if v is None else str(v) for v in values])
    if len(present) == len(values) and all(isinstance(v, int) for v in present):
        return np.array(values, dtype=np.int64)
    return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)


def collect(store: str | os.PathLike[str]) -> xr.Dataset:
    """Gather the finished points of a store into a Dataset along ``point`` (sweep index order).

    Coordinates: ``point`` (sweep index), ``chain``, ``step`` (position in its chain) and each
    parameter. Variables: each data array (ragged ones NaN-padded, with ``{key}_count``, the
    length of its first axis, and ``{key}_shape`` when later axes are ragged too), each attr
    (missing: NaN or ""), and ``final_state``. ``attrs["n_points_total"]`` tells a partial
    store from a complete one.
    """
    import xarray as xr

    st = _Store(store)
    manifest = st.read_manifest()
    if manifest is None:
        raise SweepError(f"{st.root} holds no sweep (no {MANIFEST_NAME})")
    points = [st.read_point(i) for i in sorted(st.finished())]
    n_total = sum(len(c) for c in manifest["chains"])
    param_names: list[str] = manifest["param_names"]

    coords: dict[str, Any] = {
        "point": ("point", np.array([p.index for p in points], dtype=np.int64)),
        "chain": ("point", np.array([p.chain for p in points], dtype=np.int64)),
        "step": ("point", np.array([p.step for p in points], dtype=np.int64)),
    }
    for name in param_names:
        coords[name] = ("point", np.array([p.params[name] for p in points]))
    variables: dict[str, Any] = {}

    def put(name: str, value: Any) -> None:
        if name in variables or name in coords:
            raise SweepError(f"name {name!r} is used twice (parameter, data, attr or count)")
        variables[name] = value

    data_keys = sorted({k for p in points for k in p.result.data})
    for key in data_keys:
        arrays = [p.result.data.get(key) for p in points]
        stacked, count, shapes = _stack(arrays, key)
        named = next((p.result.dims[key] for p in points if key in p.result.dims), None)
        dims = named or tuple(f"{key}_dim_{j}" for j in range(stacked.ndim - 1))
        put(key, (("point", *dims), stacked))
        if count is not None:
            put(f"{key}_count", ("point", count))
        if shapes is not None:
            put(f"{key}_shape", (("point", f"{key}_axis"), shapes))
    for key in sorted({k for p in points for k in p.result.attrs}):
        put(key, ("point", _attr_column([p.result.attrs.get(key) for p in points])))
    if any(p.result.final_state is not None for p in points):
        stacked, _, _ = _stack([p.result.final_state for p in points], "final_state")
        dims = tuple(f"state_dim_{j}" for j in range(stacked.ndim - 1))
        put("final_state", (("point", *dims), stacked))

    attrs = {
        "sweep_format": STORE_FORMAT,
        "param_names": json.dumps(param_names),
        "context_hash": manifest.get("context_hash") or "",
        "n_points_total": n_total,
        "n_points_finished": len(points),
    }
    try:
        return xr.Dataset(variables, coords=coords, attrs=attrs)
    except ValueError as exc:  # e.g. two data arrays name one dim with different sizes
        raise SweepError(f"cannot build the dataset of {st.root}: {exc}") from exc
