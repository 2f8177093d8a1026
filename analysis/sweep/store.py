"""The per-point store of a sweep: atomic point files, the manifest, and resume.

Layout of a store directory: ``sweep.json`` (the manifest), ``points/NNNNNN.npz`` (one file per
finished point) and ``.lock``.

**Atomic per-point files.** Each finished point is ``points/NNNNNN.npz`` (data, attrs, dims,
params, final state), written to a temporary file in the same directory, fsync'ed, moved into
place with :func:`os.replace` and followed by an fsync of the directory, so a crash leaves
either the whole point or nothing; temporary files are never listed as points and are removed
on the next run. ``sweep.json`` records the chains, parameter names and a hash of the context;
a resume whose request differs from it raises :class:`SweepError`.

**Resume.** Points of a chain finish in order, so the finished points of a chain are a prefix;
each chain restarts after its last finished point from that point's stored ``final_state``
(``.npz`` round-trips it bit for bit, so a resumed sweep equals an uninterrupted one exactly).
Finished points are never recomputed.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import pickle
import re
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from pendulab.output import atomic_path

from .chains import ParamValue, Point, json_value
from .errors import SweepError

try:  # fcntl is POSIX-only; without it the store simply is not locked
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "AttrValue",
    "PointResult",
    "PointStore",
    "StoredPoint",
    "checked_result",
    "describe_mismatch",
    "hash_context",
    "load_point",
    "resume_plan",
    "sweep_definition",
]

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
_MANIFEST_KEYS = frozenset({"format", "param_names", "context_hash", "chains"})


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


@dataclass(frozen=True)
class StoredPoint:
    """A finished point as stored: where it sits in the sweep, its parameters and result."""

    index: int
    chain: int
    step: int
    params: dict[str, ParamValue]
    result: PointResult


def checked_result(res: Any) -> PointResult:
    """``res`` as the store can hold it: arrays without object dtype, scalar attrs, dims that
    fit; raises TypeError / ValueError otherwise (the driver records it as a failed point)."""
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


# --------------------------------------------------------------------------- manifest


def hash_context(context: Any) -> str | None:
    """Default fingerprint of a context for the manifest (``None`` for ``None``).

    A context with a ``content_hash`` string attribute (e.g.
    :class:`pendulab.analysis.orbit_diagram.OrbitContext`, which hashes its scenario's content)
    is identified by it. Otherwise canonical JSON where possible (stable across processes and
    Python versions), else pickle (stable only for the same code and versions). A false
    mismatch only makes a resume refuse, never silently mix results; callers with a better
    identity may also pass ``context_hash=`` to :func:`run_sweep`.
    """
    if context is None:
        return None
    own = getattr(context, "content_hash", None)
    if isinstance(own, str):
        return own
    try:
        payload = json.dumps(context, sort_keys=True, default=json_value).encode()
        kind = "json"
    except (TypeError, ValueError):
        payload = pickle.dumps(context, protocol=4)
        kind = "pickle"
    return f"{kind}-sha256:{hashlib.sha256(payload).hexdigest()}"


def sweep_definition(chains: list[list[Point]], context_hash: str | None) -> dict[str, Any]:
    """The manifest of a sweep of canonical ``chains`` (see :func:`.chains.canonical_chains`)."""
    return {
        "format": STORE_FORMAT,
        "param_names": sorted(chains[0][0].params),
        "context_hash": context_hash,
        "chains": [[{"index": p.index, "params": dict(p.params)} for p in c] for c in chains],
    }


def describe_mismatch(old: dict[str, Any], new: dict[str, Any]) -> str:
    """The first difference between a stored manifest and a requested one, in words."""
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


# --------------------------------------------------------------------------- files


def _atomic_write(path: Path, write: Callable[[IO[bytes]], None]) -> None:
    # durable: a stored point must survive a power cut, not only a killed process
    with atomic_path(path, suffix=_TMP_SUFFIX, durable=True) as tmp, open(tmp, "wb") as fh:
        write(fh)


class PointStore:
    """A sweep's directory: ``sweep.json``, ``points/NNNNNN.npz``, ``.lock``."""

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

    def missing_dirs(self) -> list[Path]:
        """The store's directory and those of its parents that do not exist, deepest first."""
        out, d = [], self.root.absolute()
        while not d.exists():
            out.append(d)
            d = d.parent
        return out

    def read_manifest(self) -> dict[str, Any] | None:
        """The manifest; ``None`` if there is none, :class:`SweepError` if it is unreadable."""
        try:
            manifest = json.loads(self.manifest_path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise SweepError(
                f"cannot read {self.manifest_path} ({exc}); delete {self.root} to start over"
            ) from None
        if not isinstance(manifest, dict) or not _MANIFEST_KEYS <= set(manifest):
            raise SweepError(
                f"{self.manifest_path} is not a sweep manifest (keys {sorted(_MANIFEST_KEYS)} "
                f"expected); delete {self.root} to start over"
            )
        return manifest

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        text = json.dumps(manifest, indent=1).encode()
        _atomic_write(self.manifest_path, lambda fh: fh.write(text))

    def prepare(self) -> None:
        self.points_dir.mkdir(parents=True, exist_ok=True)
        # Leftovers of a write interrupted by a crash; we hold the lock, so none is in flight.
        for entry in os.scandir(self.points_dir):
            if entry.name.startswith(".") and entry.name.endswith(_TMP_SUFFIX):
                os.unlink(entry.path)

    def remove_if_empty(self, created: list[Path]) -> None:
        """Undo a start that stored no point: remove the manifest, ``points/`` and the lock,
        then each directory in ``created`` (deepest first) while it is empty, so the next
        command finds the place as it was before. Keeps everything if a point is stored."""
        if self.finished():
            return
        self.prepare()  # removes leftover temporary files
        with contextlib.suppress(FileNotFoundError):
            self.manifest_path.unlink()
        with contextlib.suppress(OSError):
            self.points_dir.rmdir()  # only if empty: foreign files stay
        with contextlib.suppress(FileNotFoundError):
            (self.root / LOCK_NAME).unlink()
        for d in created:
            try:
                d.rmdir()
            except OSError:  # not empty (someone else's files) or already gone
                break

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
                raise SweepError(
                    f"another sweep is running on {self.root}; wait for it to finish or stop "
                    "it, then rerun with --resume"
                ) from exc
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
            if meta.get("index") != index:
                raise ValueError(f"it holds point {meta.get('index')}")
            result = PointResult(
                data=data,
                attrs=dict(meta["attrs"]),
                final_state=state,
                dims={k: tuple(v) for k, v in meta["dims"].items()},
            )
            return StoredPoint(index, meta["chain"], meta["step"], dict(meta["params"]), result)
        except (OSError, EOFError, ValueError, KeyError, TypeError, AttributeError,
                zipfile.BadZipFile) as exc:
            # Not written by this store (they are atomic): damaged or edited by hand.
            raise SweepError(
                f"cannot read point file {path} ({type(exc).__name__}: {exc}); delete it and "
                "rerun with --resume to recompute it"
            ) from None


def load_point(store: str | os.PathLike[str], index: int) -> StoredPoint:
    """Read one finished point back from a store."""
    return PointStore(store).read_point(index)


def resume_plan(
    store: PointStore, chains: list[list[Point]], finished: set[int]
) -> list[tuple[int, int, np.ndarray | None]]:
    """For each unfinished chain: (chain id, first position to run, state to start from)."""
    tasks = []
    for cid, chain in enumerate(chains):
        done = [p.index in finished for p in chain]
        last = max((i for i, d in enumerate(done) if d), default=-1)
        if not all(done[: last + 1]):
            gap = chain[done.index(False)].index
            raise SweepError(
                f"{store.root}: point {gap} of chain {cid} is missing although a later "
                "point is stored (files deleted by hand?); delete the later points of the "
                "chain and rerun with --resume, or delete the folder to start over"
            )
        if last == len(chain) - 1:
            continue
        state = store.read_point(chain[last].index).result.final_state if last >= 0 else None
        tasks.append((cid, last + 1, state))
    return tasks
