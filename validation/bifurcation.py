"""Orbit-diagram agreement: an engine's stroboscopic orbit diagram over an omega range against
the reference's, point by point in omega.

Every omega is a fresh start from the scenario's initial state (no continuation: an engine
then cannot inherit the reference's branch, and each point is independent), run for
``periods`` forcing periods ``T = 2 pi / omega`` and sampled at ``t_start + n T`` (engines
resample onto those exact times); the last ``record`` samples are the recorded set. The
points compared are the world positions ``(x1, y1, x2, y2)`` of m1 and m2 (m), so the set
distance has one unit. Per omega:

- the detected period (:func:`pendulab.analysis.periods.detect_period`, robust mode; 0: none
  found up to ``max_period``: quasi-periodic, chaotic or still in its transient);
- the distance between the recorded sets (:func:`pendulab.analysis.periods.set_distance`:
  ``mean`` is gated, ``hausdorff`` reported), meaningful for periodic clusters and chaotic
  clouds alike;
- a gap where a run did not complete the recorded periods (an l1 bound, divergence): it is
  shown as a gap, and a gap on one side only counts as a disagreement.

A diagram is a sweep of :mod:`pendulab.analysis.sweep` (one fresh chain per omega, the point
function :func:`orbit_agreement_point`), so it runs on the same executors (serial, local
processes, ``dask://HOST:PORT``) and writes the same atomic per-point store, which a rerun with
``resume=True`` continues without recomputing a finished omega. Each diagram's store is a
folder below ``store_root`` named by the content hash of its scenario, backend and settings, so
a resumed run never mixes points of another request.

CI uses :data:`CI` (20 omega values over the Fig. 9 range, 30 periods, the last 12 recorded);
``pendulab validate orbit:engine_agreement --full`` uses :data:`FULL` (the Fig. 9 grid of 250
values, 400 periods, the last 100 recorded) for every backend. Wall times measured on 2 shared
(heavily loaded) cores, 2 worker processes: CI reference 6-7 s, exudyn (the cheapest engine,
hence the CI one) 145-225 s. FULL is 167 times the CI work per backend: extrapolated, about
17 min for the reference, 7-10 h for exudyn, 9-13 h for mujoco and 17-25 h for pymunk
(0.41, 0.54, 1.0 s of wall time per simulated second at their accurate options). Fresh starts
make every omega independent, so ``PENDULAB_WORKERS`` (or a dask cluster) scales it over more
cores, and ``--resume`` continues a long run after an interruption.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import re
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pendulab.analysis.sweep import PointResult, fresh_chains, load_point, run_sweep, usable_cpus

if TYPE_CHECKING:
    import distributed

    from pendulab.scenario import Scenario

__all__ = ["OrbitSettings", "CI", "FULL", "OrbitDiagram", "OrbitComparison", "OrbitPointContext",
           "orbit_agreement_point", "orbit_diagram", "compare_orbit_diagrams", "default_workers"]

POINT_VARS = ("x1", "y1", "x2", "y2")
OMEGA = "excitation.omega"


@dataclass(frozen=True)
class OrbitSettings:
    """omega grid (rad/s), forcing periods per run, recorded periods (the last ones)."""

    omega_start: float
    omega_stop: float
    num: int
    periods: int
    record: int
    max_period: int = 16

    @property
    def omegas(self) -> np.ndarray:
        return np.linspace(self.omega_start, self.omega_stop, self.num)


# The Fig. 9 range (7.9 ... 8.996 rad/s). CI: 20 values, 30 periods, the last 12 recorded
# (sized for the CI budget: about 460 simulated seconds per backend).
CI = OrbitSettings(7.9, 8.996, 20, 30, 12)
# Offline: the paper's grid of 250 values, 400 periods, the last 100 recorded.
FULL = OrbitSettings(7.9, 8.996, 250, 400, 100)


@dataclass
class OrbitDiagram:
    """Stroboscopic point sets per omega: ``points[i]`` is (record, 4) in m or None (gap).

    ``wall_time`` (s) is what this call took; ``n_stored`` of the omegas came from the store
    of an earlier run (resume) and cost nothing now."""

    backend: str
    omegas: np.ndarray
    points: list[np.ndarray | None]
    l1: list[np.ndarray | None]
    statuses: list[str]
    periods: np.ndarray
    wall_time: float
    n_stored: int = 0


@dataclass(frozen=True)
class OrbitPointContext:
    """What every point of one diagram shares: the scenario itself (a worker never reads the
    user's file), the backend and the settings."""

    scenario: Scenario
    backend: str
    settings: OrbitSettings

    @property
    def content_hash(self) -> str:
        """The sweep manifest's identity of this context: scenario content, backend, settings."""
        return "sha256:" + self.scenario.hash + ":" + json.dumps(
            [self.backend, dataclasses.astuple(self.settings)])


def _stroboscopic_run(scenario, backend: str, omega: float, settings: OrbitSettings):
    import pendulab

    T = 2.0 * math.pi / omega
    t0 = scenario.simulation.t_start
    t = t0 + T * np.arange(settings.periods + 1)
    sc = scenario.replace(**{OMEGA: float(omega), "simulation.t_end": float(t[-1]),
                             "simulation.horizon": 0.0})
    try:
        traj = pendulab.simulate(sc, backend=backend, t_eval=t)
    except Exception as exc:  # an engine failing at one omega is a gap, not a crash
        return None, None, f"failed: {type(exc).__name__}: {exc}"
    status = str(traj.attrs.get("status"))
    n = traj.sizes["time"]
    if status != "completed" or n < settings.periods + 1:
        return None, None, status
    pts = np.column_stack([traj[k].values[-settings.record:] for k in POINT_VARS])
    if not np.all(np.isfinite(pts)):
        return None, None, "diverged"
    return pts, traj["l1"].values[-settings.record:], status


def orbit_agreement_point(params: dict[str, Any], initial_state: np.ndarray | None,
                          ctx: OrbitPointContext) -> PointResult:
    """One omega of an orbit diagram (a sweep point function, fresh start): the recorded world
    positions ``points`` (record, 4) in m and ``l1`` (m), the status and the detected period
    (-1 and no data: a gap)."""
    from pendulab.analysis.periods import detect_period

    pts, l1, status = _stroboscopic_run(ctx.scenario, ctx.backend, float(params[OMEGA]),
                                        ctx.settings)
    if pts is None:
        return PointResult(attrs={"status": status, "period": -1})
    return PointResult(data={"points": pts, "l1": l1},
                       attrs={"status": status,
                              "period": detect_period(pts, ctx.settings.max_period)},
                       dims={"points": ("sample", "coordinate"), "l1": ("sample",)})


def default_workers() -> int:
    """Processes for an orbit diagram: ``PENDULAB_WORKERS`` or the usable CPUs, at most 2
    (the CI budget is set for 2 cores)."""
    env = os.environ.get("PENDULAB_WORKERS")
    if env:
        return max(1, int(env))
    return max(1, min(2, usable_cpus()))


def _store_name(ctx: OrbitPointContext) -> str:
    label = re.sub(r"[^\w.-]+", "_", f"{ctx.scenario.full_name}-{ctx.backend}")
    return f"{label}-{hashlib.sha256(ctx.content_hash.encode()).hexdigest()[:16]}"


@contextlib.contextmanager
def _store_folder(store_root: str | os.PathLike[str] | None,
                  ctx: OrbitPointContext) -> Iterator[Path]:
    if store_root is not None:
        yield Path(store_root) / _store_name(ctx)
        return
    with tempfile.TemporaryDirectory(prefix="pendulab-orbit-") as tmp:
        yield Path(tmp)


def orbit_diagram(scenario, backend: str, settings: OrbitSettings = CI, *,
                  workers: int | None = None, executor: str | distributed.Client = "local",
                  store_root: str | os.PathLike[str] | None = None,
                  resume: bool = False) -> OrbitDiagram:
    """The orbit diagram of ``scenario`` on ``backend`` (fresh start per omega) as a sweep.

    ``executor``: ``"local"`` (``workers`` processes, default :func:`default_workers`; 1: in
    this process), ``"serial"``, ``"dask://HOST:PORT"`` or a ``distributed.Client``.
    ``store_root``: folder of the per-point stores (None: a temporary store, discarded);
    ``resume``: continue the stored diagram of this very request instead of recomputing it.
    """
    omegas = settings.omegas
    ctx = OrbitPointContext(scenario, backend, settings)
    chains = fresh_chains(OMEGA, omegas)
    n_workers = min(workers or default_workers(), omegas.size)
    if executor == "local" and n_workers <= 1:
        executor = "serial"  # one worker: no process to start
    from pendulab import progress as prog

    t_wall = time.perf_counter()
    with _store_folder(store_root, ctx) as store:
        res = run_sweep(orbit_agreement_point, chains, store, context=ctx, executor=executor,
                        n_workers=n_workers, resume=resume, overwrite=True,
                        progress=prog.enabled(), desc=f"orbit diagram {backend}")
        # one chain per omega, numbered in omega order
        stored = [load_point(store, p.index).result for chain in chains for p in chain]
    pts = [r.data.get("points") for r in stored]
    return OrbitDiagram(backend, omegas, pts, [r.data.get("l1") for r in stored],
                        [str(r.attrs["status"]) for r in stored],
                        np.array([r.attrs["period"] for r in stored], dtype=int),
                        time.perf_counter() - t_wall, res.n_already_done)


@dataclass
class OrbitComparison:
    """Per-omega agreement of an engine's diagram with the reference's (see module doc).

    ``distance_mean`` / ``distance_hausdorff`` (m) are NaN where either side is a gap;
    periods are -1 for a gap.
    """

    backend: str
    scenario: str
    settings: OrbitSettings
    omegas: np.ndarray
    period_ref: np.ndarray
    period_eng: np.ndarray
    distance_mean: np.ndarray
    distance_hausdorff: np.ndarray
    gap_ref: np.ndarray
    gap_eng: np.ndarray
    wall_ref: float
    wall_eng: float
    ref: OrbitDiagram | None = field(default=None, repr=False)
    eng: OrbitDiagram | None = field(default=None, repr=False)

    def metrics(self) -> dict[str, float]:
        """Gated numbers: median and largest set distance (m) over the omegas both sides ran,
        the number of omegas whose detected period differs, and of one-sided gaps."""
        both = ~self.gap_ref & ~self.gap_eng
        d = self.distance_mean[both]
        return {
            "orbit_distance_median": float(np.median(d)) if d.size else math.nan,
            "orbit_distance_max": float(np.max(d)) if d.size else math.nan,
            "orbit_period_mismatch": float(np.count_nonzero(
                both & (self.period_ref != self.period_eng))),
            "orbit_gap_mismatch": float(np.count_nonzero(self.gap_ref != self.gap_eng)),
            "wall_time": self.wall_eng,
        }


def compare_orbit_diagrams(ref: OrbitDiagram, eng: OrbitDiagram, scenario: str = "",
                           settings: OrbitSettings = CI) -> OrbitComparison:
    from pendulab.analysis.periods import set_distance

    n = ref.omegas.size
    if eng.omegas.size != n or not np.allclose(eng.omegas, ref.omegas):
        raise ValueError("orbit diagrams over different omega grids")
    dm = np.full(n, np.nan)
    dh = np.full(n, np.nan)
    for i in range(n):
        a, b = ref.points[i], eng.points[i]
        if a is not None and b is not None:
            d = set_distance(a, b)
            dm[i], dh[i] = d.mean, d.hausdorff
    gap_ref = np.array([p is None for p in ref.points])
    gap_eng = np.array([p is None for p in eng.points])
    return OrbitComparison(eng.backend, scenario, settings, ref.omegas, ref.periods,
                           eng.periods, dm, dh, gap_ref, gap_eng, ref.wall_time, eng.wall_time,
                           ref, eng)
