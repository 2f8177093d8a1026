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

CI uses :data:`CI` (20 omega values over the Fig. 9 range, 30 periods, the last 12 recorded);
``pendulab validate orbit:engine_agreement --full`` uses :data:`FULL` (the Fig. 9 grid of 250
values, 400 periods, the last 100 recorded) for every backend. Wall times measured on 2 shared
(heavily loaded) cores, 2 worker processes: CI reference 6-7 s, exudyn (the cheapest engine,
hence the CI one) 145-225 s. FULL is 167 times the CI work per backend: extrapolated, about
17 min for the reference, 7-10 h for exudyn, 9-13 h for mujoco and 17-25 h for pymunk
(0.41, 0.54, 1.0 s of wall time per simulated second at their accurate options). Fresh starts
make every omega independent, so ``PENDULAB_WORKERS`` scales it over more cores.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["OrbitSettings", "CI", "FULL", "OrbitDiagram", "OrbitComparison", "orbit_diagram",
           "compare_orbit_diagrams"]

POINT_VARS = ("x1", "y1", "x2", "y2")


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
    """Stroboscopic point sets per omega: ``points[i]`` is (record, 4) in m or None (gap)."""

    backend: str
    omegas: np.ndarray
    points: list[np.ndarray | None]
    l1: list[np.ndarray | None]
    statuses: list[str]
    periods: np.ndarray
    wall_time: float


def _stroboscopic_run(scenario, backend: str, omega: float, settings: OrbitSettings):
    import pendulab

    T = 2.0 * math.pi / omega
    t0 = scenario.simulation.t_start
    t = t0 + T * np.arange(settings.periods + 1)
    sc = scenario.replace(**{"excitation.omega": float(omega), "simulation.t_end": float(t[-1]),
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


_WORKER: dict = {}


def _init_worker(data: dict, source: str, variant: str, backend: str,
                 settings: OrbitSettings) -> None:
    from pendulab.scenario import _build

    # A Scenario holds read-only mappings that do not pickle; its plain dict does.
    _WORKER.update(scenario=_build(data, source, variant), backend=backend, settings=settings)


def _worker_run(omega: float):
    return _stroboscopic_run(_WORKER["scenario"], _WORKER["backend"], omega,
                             _WORKER["settings"])


def default_workers() -> int:
    """Processes for an orbit diagram: ``PENDULAB_WORKERS`` or the usable CPUs, at most 2
    (the CI budget is set for 2 cores)."""
    env = os.environ.get("PENDULAB_WORKERS")
    if env:
        return max(1, int(env))
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(2, n or 1))


def orbit_diagram(scenario, backend: str, settings: OrbitSettings = CI, *,
                  workers: int | None = None) -> OrbitDiagram:
    """The orbit diagram of ``scenario`` on ``backend`` (fresh start per omega), computed in
    ``workers`` processes (default :func:`default_workers`; 1: in this process)."""
    import concurrent.futures as cf
    import multiprocessing

    from pendulab.analysis.periods import detect_period

    from pendulab import progress as prog

    omegas = settings.omegas
    workers = min(workers or default_workers(), omegas.size)
    t_wall = time.perf_counter()
    with prog.bar(omegas.size, f"orbit diagram {backend}", unit="omega") as bar:
        if workers <= 1:
            results = []
            for om in omegas:
                results.append(_stroboscopic_run(scenario, backend, float(om), settings))
                bar.update(1)
        else:
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods
                                              else "spawn")
            with cf.ProcessPoolExecutor(
                    workers, mp_context=ctx, initializer=_init_worker,
                    initargs=(scenario.to_dict(), scenario.source, scenario.variant, backend,
                              settings)) as pool:
                futures = [pool.submit(_worker_run, float(om)) for om in omegas]
                for _ in cf.as_completed(futures):
                    bar.update(1)
                results = [f.result() for f in futures]
    pts = [r[0] for r in results]
    periods = np.array([detect_period(p, settings.max_period) if p is not None else -1
                        for p in pts], dtype=int)
    return OrbitDiagram(backend, omegas, pts, [r[1] for r in results], [r[2] for r in results],
                        periods, time.perf_counter() - t_wall)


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
