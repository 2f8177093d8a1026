"""Chains of sweep points: what runs in order, what runs in parallel.

A sweep is a list of *chains*; a chain is an ordered list of :class:`Point` (parameter values
plus the point's integer index in the sweep). Chains run in parallel; the points of one chain
run in order, each starting from the ``final_state`` of the previous one. That one structure
covers

* orbit-diagram continuation: one chain per direction (:func:`continuation_chains`),
* fresh starts: one chain per point (:func:`fresh_chains`),
* two-parameter maps: one chain per row (:func:`grid_chains`).

**Chunked continuation** (:func:`split_chain`): a continuation chain is inherently serial, so a
250-value up/down diagram keeps at most two cores busy. Splitting each direction into chunks
that each continue from their own (fresh) start uses more cores, at the cost of a new transient
and possibly a different attractor branch at every chunk boundary — which is where hysteresis
shows, so use it for throughput, not to locate the edges of a hysteresis loop.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from .errors import SweepError

__all__ = [
    "ParamValue",
    "Point",
    "canonical_chains",
    "continuation_chains",
    "fresh_chains",
    "grid_chains",
    "json_value",
    "make_chains",
    "split_chain",
]

ParamValue = str | int | float | bool
RESERVED_NAMES = frozenset({"point", "chain", "step", "final_state"})  # coordinates of collect

T = TypeVar("T")


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its index in the sweep and its parameter values."""

    index: int
    params: Mapping[str, ParamValue]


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


def json_value(obj: Any) -> Any:
    """``json.dumps`` hook for what sweeps carry: numpy scalars and arrays, dataclasses, paths."""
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


def _canonical(obj: Any) -> Any:
    # A JSON round trip gives the values exactly as a resumed run will read them back from the
    # manifest, so fresh and resumed runs hand identical Python objects to the point function.
    return json.loads(json.dumps(obj, default=json_value))


def canonical_chains(chains: Sequence[Sequence[Point]]) -> list[list[Point]]:
    """Check a sweep's chains and return them with parameters as the manifest stores them.

    Raises :class:`SweepError` for an empty sweep or chain, a repeated or negative index, a
    non-scalar parameter, a reserved parameter name or points with different parameter names.
    """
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
                if names & RESERVED_NAMES:
                    raise SweepError(
                        f"parameter names {sorted(names & RESERVED_NAMES)} are reserved"
                    )
            elif set(params) != names:
                raise SweepError(
                    f"point {p.index} has parameters {sorted(params)}, others {sorted(names)}"
                )
            canon.append(Point(int(p.index), params))
        out.append(canon)
    return out
