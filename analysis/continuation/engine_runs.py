"""Batches of independent one-period engine runs: the hook through which a finite-difference
monodromy's columns (and its ``dP/dp`` run) reach the engine.

A runner is any callable ``runner(states, params) -> list[RunOutcome]``: run ``i`` restarts the
engine from the 8-state ``states[i]`` at phase 0 with the continuation key set to
``params[i]`` and returns the state one forcing period later (angles as the engine reports
them) or the status it ended with. The runs of one batch are independent, so a runner may
spread them over processes, or hand them to an engine's own batch API.

* :class:`SerialRuns`: in this process, on one :class:`pendulab.analysis.system.EngineSystem`.
* :class:`ProcessRuns`: a pool of worker processes, each with its own engine system built once;
  a batch is cut into one contiguous chunk per worker. Engines are deterministic, so the images
  equal :class:`SerialRuns`' bit for bit. Each chunk reports the CPU seconds its worker spent,
  summed in :attr:`ProcessRuns.worker_cpu_s` (a benchmark's CPU time on both cores).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pendulab import progress

from ..system import EngineSystem, system_for

__all__ = ["RunOutcome", "RunBatch", "SerialRuns", "ProcessRuns", "one_period"]

N = 8


@dataclass(frozen=True)
class RunOutcome:
    """One one-period run: ``image`` (shape (8,), state units) when it completed, else None
    and ``status`` says why (e.g. ``l1_lower_bound``)."""

    image: np.ndarray | None
    status: str = "completed"


class RunBatch(Protocol):
    """``runner(states (k, 8), params (k,)) -> k outcomes``, in order."""

    def __call__(self, states: np.ndarray, params: Sequence[float]) -> list[RunOutcome]: ...


def one_period(system: EngineSystem, key: str, y: np.ndarray, p: float, t0: float
               ) -> RunOutcome:
    """One forcing period of ``system`` from ``y`` at ``t0`` (s) with ``key = p``; a value
    outside the key's domain raises the scenario's error (ScenarioError or ValueError)."""
    system.set_parameter(key, float(p))
    system.reinit(np.asarray(y, float)[:N], t0)
    was = progress.enabled()
    progress.set_enabled(False)  # no bar per one-period run
    try:
        out = system.step(1)
    finally:
        progress.set_enabled(was)
    if system.status != "completed":
        return RunOutcome(None, system.status)
    return RunOutcome(np.array(out, float))


class SerialRuns:
    """The runs one after the other on ``system``, in this process."""

    def __init__(self, system: EngineSystem, key: str, t0: float = 0.0):
        self.system, self.key, self.t0 = system, key, float(t0)

    def __call__(self, states: np.ndarray, params: Sequence[float]) -> list[RunOutcome]:
        return [one_period(self.system, self.key, y, p, self.t0)
                for y, p in zip(states, params, strict=True)]


# --------------------------------------------------------------------- worker processes
_worker: tuple[EngineSystem, str, float] | None = None


def _start_worker(scenario, backend: str, key: str, t0: float) -> None:
    global _worker
    progress.set_enabled(False)
    _worker = (system_for(scenario, backend), key, t0)


def _run_chunk(states: np.ndarray, params: list[float]) -> tuple[list[RunOutcome], float]:
    assert _worker is not None, "worker not started"
    system, key, t0 = _worker
    cpu = time.process_time()
    out = [one_period(system, key, y, p, t0) for y, p in zip(states, params, strict=True)]
    return out, time.process_time() - cpu


def _context() -> multiprocessing.context.BaseContext:
    # as the sweeps' local executor: a fresh interpreter per worker, no engine state inherited
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


class ProcessRuns:
    """The runs of a batch on ``workers`` processes (started on the first batch, by
    forkserver where there is one: no engine state is inherited), each holding its own engine
    system of ``scenario``.

    Call :meth:`close` (or use it as a context manager) to stop the workers."""

    def __init__(self, scenario, backend: str, key: str, *, workers: int = 2, t0: float = 0.0):
        if workers < 1:
            raise ValueError(f"workers = {workers}: needs at least 1")
        self.scenario, self.backend, self.key = scenario, backend, key
        self.workers, self.t0 = int(workers), float(t0)
        self.worker_cpu_s = 0.0
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None

    def _executor(self) -> concurrent.futures.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = concurrent.futures.ProcessPoolExecutor(
                self.workers, mp_context=_context(),
                initializer=_start_worker,
                initargs=(self.scenario, self.backend, self.key, self.t0))
        return self._pool

    def __call__(self, states: np.ndarray, params: Sequence[float]) -> list[RunOutcome]:
        states = np.asarray(states, float)
        params = [float(p) for p in params]
        cuts = np.array_split(np.arange(len(params)), min(self.workers, len(params)))
        pool = self._executor()
        futures = [pool.submit(_run_chunk, states[c], [params[i] for i in c])
                   for c in cuts if c.size]
        out: list[RunOutcome] = []
        for f in futures:
            chunk, cpu = f.result()
            out += chunk
            self.worker_cpu_s += cpu
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self) -> ProcessRuns:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
