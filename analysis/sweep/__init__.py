"""Parameter sweeps: chains of points, executors, an atomic per-point store, and resume.

This package is generic: it knows nothing about the pendulum. A sweep is a list of chains of
:class:`Point` (:mod:`.chains`); :func:`run_sweep` (:mod:`.runner`) runs a point function over
them on an executor (:mod:`.executors`: serial, local processes, dask) and writes each finished
point atomically to a store that a later run resumes (:mod:`.store`); :func:`collect`
(:mod:`.collect`) turns a store into an :class:`xarray.Dataset`.
"""

from __future__ import annotations

from .chains import (
    Point,
    continuation_chains,
    fresh_chains,
    grid_chains,
    make_chains,
    split_chain,
)
from .collect import collect
from .errors import SweepError
from .executors import executor_kind, usable_cpus
from .runner import SweepResult, run_sweep
from .store import PointResult, StoredPoint, hash_context, load_point

__all__ = [
    "Point",
    "PointResult",
    "StoredPoint",
    "SweepError",
    "SweepResult",
    "collect",
    "continuation_chains",
    "executor_kind",
    "fresh_chains",
    "grid_chains",
    "hash_context",
    "load_point",
    "make_chains",
    "run_sweep",
    "split_chain",
    "usable_cpus",
]
