"""Engine orbit diagrams against the reference's, with continuation, as sweeps.

**Protocol.** Both sides run the orbit diagram of a scenario over an omega grid
(:mod:`.orbit_presets`) as the reference's ``pendulab sweep`` does: an up pass and a down
pass, each omega ``periods`` forcing periods T = 2 pi / omega starting at t = 0 from the
previous omega's final state (the phase reset: a run ends after whole periods, so the forcing
phase restarts where it was), the last ``record`` stroboscopic samples recorded. The point
function is :func:`pendulab.analysis.orbit_diagram.orbit_point` on
:func:`pendulab.analysis.system.system_for`, the same code for every backend.

**Starts.** The reference first settles ``settle`` periods from the scenario's initial state
at each pass's first omega (in this process: the reference is ~100 times faster than an
engine), then runs its two passes as one unbroken chain each. Every engine chain starts from
the reference's state at its first omega (the state the reference's own pass started that
omega from), so the engine begins on the reference's attractor and has only the offset
between the two attractors to settle. An engine pass is one chain (``chunk = 0``) or chains of
``chunk`` omegas, which a cluster runs side by side; within a chain the engine continues on
its own, so an engine that drifts to another branch shows as a disagreement. An engine point
that ends on an l1 bound (a gap) hands on no state: the chain's next omega starts again from
the reference's state there, as a chain's first one does (handing on the gap's own start
state, as the reference's passes and ``pendulab sweep`` do, kept an engine on the bound for
the rest of its pass: pymunk's ``standard`` run lost 44 omegas that way).

**Distribution.** The reference's passes are one sweep; all engines' chains are one second
sweep (a point's parameters name its engine), so ``dask://HOST:PORT`` spreads every (engine,
omega chain) over the cluster at once. Each sweep writes the sweep runner's atomic per-point
store below ``store_root`` (a folder named by the hash of the request), which ``resume=True``
continues without recomputing a finished omega; a lost dask worker's points run again
elsewhere (:class:`pendulab.analysis.sweep.executors.DaskExecutor`).

**Comparison.** Per pass and omega: the detected periods, the set distance of the recorded
world positions (x1, y1, x2, y2) of m1 and m2 (m) and a verdict (:mod:`.orbit_verdict`).
The positions are taken relative to the slider pulley: every stroboscopic sample has the same
forcing phase, so the slider offset is one constant on both sides and drops out of every
distance.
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
from collections.abc import Iterator, Sequence
from dataclasses import astuple, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pendulab.analysis.sweep import (
    Point,
    PointResult,
    load_point,
    make_chains,
    run_sweep,
    usable_cpus,
)
from pendulab.validation.orbit_presets import CI, FULL, PERIOD_ONE_RANGE, OrbitSettings
from pendulab.validation.orbit_verdict import DISAGREE, omega_verdict, pass_verdict

if TYPE_CHECKING:
    import distributed

    from pendulab.scenario import Scenario

__all__ = ["OrbitSettings", "CI", "FULL", "PASSES", "OrbitDiagram", "OrbitComparison",
           "ChainContext", "orbit_chain_point", "reference_starts", "run_comparison",
           "compare_orbit_diagrams", "default_workers", "world_points"]

OMEGA = "excitation.omega"
ENGINE = "engine"  # point parameter: the backend the point runs on
START = "start"  # point parameter: row of the start table for the point when it starts afresh
PASS = "pass"  # point parameter: "up" or "down"
PASSES = ("up", "down")
REFERENCE = "reference"


@dataclass(frozen=True)
class ChainContext:
    """What every point of one sweep shares (picklable; a worker never reads the user's
    file): each backend's scenario with its validation overrides, the start states
    (rows of 8-states, SI) that chains begin from, and the settings. ``restart_after_gap``:
    the engines' sweep, whose points after a gap start afresh from the start table."""

    scenarios: tuple[tuple[str, Scenario], ...]
    starts: tuple[tuple[float, ...], ...]
    settings: OrbitSettings
    restart_after_gap: bool = False

    def scenario_of(self, backend: str) -> Scenario:
        return dict(self.scenarios)[backend]

    @property
    def content_hash(self) -> str:
        """The sweep manifest's identity: scenario contents, backends, starts, settings."""
        starts = hashlib.sha256(np.asarray(self.starts, float).tobytes()).hexdigest()
        return "sha256:" + json.dumps([[b, sc.hash] for b, sc in self.scenarios]
                                      + [starts, list(astuple(self.settings)),
                                         self.restart_after_gap])


def _sweep_scenario(sc: Scenario, settings: OrbitSettings) -> Scenario:
    return sc.replace(**{"sweep.periods": settings.periods,
                         "sweep.record_from": settings.periods - settings.record})


def orbit_chain_point(params: dict[str, Any], initial_state: np.ndarray | None,
                      ctx: ChainContext) -> PointResult:
    """One omega of one backend's pass (a sweep point function): the first point of a chain,
    and an engine's point after a gap, starts from ``ctx.starts[params["start"]]``, the others
    from the previous point's final state (:func:`pendulab.analysis.orbit_diagram.orbit_point`
    does the rest). An engine's gap hands on no state (see the module docstring)."""
    from pendulab.analysis.orbit_diagram import OrbitContext, orbit_point

    backend = str(params[ENGINE])
    y0 = np.asarray(ctx.starts[int(params[START])], float) if initial_state is None \
        else initial_state
    octx = OrbitContext(_sweep_scenario(ctx.scenario_of(backend), ctx.settings),
                        backend=backend, max_period=ctx.settings.max_period)
    res = orbit_point({OMEGA: float(params[OMEGA])}, y0, octx)
    if ctx.restart_after_gap and res.attrs["gap"]:
        res = dataclasses.replace(res, final_state=None)
    return res


def default_workers() -> int:
    """Processes for the comparison: ``PENDULAB_WORKERS`` or the usable CPUs, at most 2
    (the CI budget is set for 2 cores)."""
    env = os.environ.get("PENDULAB_WORKERS")
    if env:
        return max(1, int(env))
    return max(1, min(2, usable_cpus()))


def _pass_omegas(omegas: np.ndarray, pass_name: str) -> np.ndarray:
    return omegas if pass_name == "up" else omegas[::-1]


def reference_starts(scenario: Scenario, settings: OrbitSettings) -> np.ndarray:
    """The reference's state (2, 8) after ``settle`` periods from the scenario's initial
    state at the first omega of each pass (up: the lowest, down: the highest); the initial
    state itself where the settling run meets a bound (below 8.0 rad/s l1 reaches its
    bound: the pass then begins as a fresh start would, as ``pendulab sweep`` does)."""
    from pendulab.analysis.system import system_for

    out = []
    for p in PASSES:
        om = float(_pass_omegas(settings.omegas, p)[0])
        system = system_for(scenario.replace(**{OMEGA: om}), REFERENCE)
        start = system.state
        if settings.settle:
            system.step(settings.settle)
        out.append(system.state if system.status == "completed" else start)
    return np.array(out)


@dataclass
class OrbitDiagram:
    """One backend's diagram, per pass (``PASSES``) and omega in increasing order:
    ``points[k][i]`` (record, 4) world positions (m) or None (a gap), ``l1[k][i]`` (m),
    ``periods[k, i]`` (-1: gap), ``start_states[k, i]`` (8,) the state that omega began
    from. ``cpu_s`` (s): the points' own run times summed (this call's or the stored run's);
    ``n_stored``: points this call took from an earlier run's store (resume)."""

    backend: str
    omegas: np.ndarray
    points: list[list[np.ndarray | None]]
    l1: list[list[np.ndarray | None]]
    periods: np.ndarray
    statuses: list[list[str]]
    start_states: np.ndarray
    cpu_s: float
    n_stored: int = 0


def world_points(state: np.ndarray, scenario: Scenario) -> np.ndarray:
    """World positions (x1, y1, x2, y2) of m1 and m2 (m, relative to the slider pulley) of
    8-states (n, 8)."""
    from pendulab.models.geometry import positions

    rig = scenario.rig
    p = positions(state[:, :4].T, 0.0, rig.s, rig.Ln, rig.l20)
    return np.column_stack([p.x1, p.y1, p.x2, p.y2])


def _store_name(tag: str, ctx: ChainContext) -> str:
    label = re.sub(r"[^\w.-]+", "_", tag)
    return f"{label}-{hashlib.sha256(ctx.content_hash.encode()).hexdigest()[:16]}"


@contextlib.contextmanager
def _store_folder(store_root: str | os.PathLike[str] | None, tag: str,
                  ctx: ChainContext) -> Iterator[Path]:
    if store_root is not None:
        yield Path(store_root) / _store_name(tag, ctx)
        return
    with tempfile.TemporaryDirectory(prefix="pendulab-orbit-") as tmp:
        yield Path(tmp)


@dataclass(frozen=True)
class _Execution:
    executor: Any
    workers: int | None
    store_root: str | os.PathLike[str] | None
    resume: bool


def _run(tag: str, ctx: ChainContext, groups: list[list[dict[str, Any]]],
         how: _Execution, desc: str) -> tuple[list[list[Point]], dict, set[int]]:
    """Run one sweep; (chains, stored points by index, indices computed by this call)."""
    from pendulab import progress as prog

    chains = make_chains(groups)
    executor, n_workers = how.executor, min(how.workers or default_workers(), len(chains))
    if executor == "local" and n_workers <= 1:
        executor = "serial"  # one worker: no process to start
    with _store_folder(how.store_root, tag, ctx) as store:
        res = run_sweep(orbit_chain_point, chains, store, context=ctx,
                        context_hash=ctx.content_hash, executor=executor,
                        n_workers=n_workers, resume=how.resume, overwrite=True,
                        progress=prog.enabled(), desc=desc)
        stored = {p.index: load_point(store, p.index) for c in chains for p in c}
    return chains, stored, set(res.computed)


def _diagram(backend: str, scenario: Scenario, settings: OrbitSettings, chains, stored,
             starts: np.ndarray, computed: set[int]) -> OrbitDiagram:
    """Collect ``backend``'s points of a finished sweep, by pass and increasing omega."""
    omegas = settings.omegas
    n = omegas.size
    points: list[list[np.ndarray | None]] = [[None] * n for _ in PASSES]
    l1: list[list[np.ndarray | None]] = [[None] * n for _ in PASSES]
    periods = np.full((len(PASSES), n), -1, dtype=int)
    statuses = [[""] * n for _ in PASSES]
    start_states = np.full((len(PASSES), n, 8), np.nan)
    cpu, n_stored = 0.0, 0
    for chain in chains:
        if chain[0].params[ENGINE] != backend:
            continue
        state = None
        for pt in chain:
            if state is None:  # the chain's first point, or an engine's point after a gap
                state = starts[int(pt.params[START])]
            k = PASSES.index(str(pt.params[PASS]))
            i = int(np.argmin(np.abs(omegas - float(pt.params[OMEGA]))))
            r = stored[pt.index].result
            n_stored += pt.index not in computed
            start_states[k, i] = state
            statuses[k][i] = str(r.attrs["status"])
            cpu += float(r.attrs.get("wall_s", 0.0))
            if not r.attrs.get("gap"):
                y = r.data["state"]
                points[k][i] = world_points(y, scenario)
                l1[k][i] = y[:, 0].copy()
                periods[k, i] = int(r.attrs["period"])
            state = r.final_state
    return OrbitDiagram(backend, omegas, points, l1, periods, statuses, start_states, cpu,
                        n_stored)


def _groups(backend: str, settings: OrbitSettings, chunk: int,
            start_row: dict[tuple[int, int], int]) -> list[list[dict[str, Any]]]:
    """The chains of one backend: each pass split into runs of ``chunk`` omegas; each point
    names the row it starts from when it starts afresh, ``start_row[(pass, position in
    pass)]``, or its chain's first row where that has no entry."""
    out = []
    for k, p in enumerate(PASSES):
        seq = _pass_omegas(settings.omegas, p)
        for j0 in range(0, seq.size, chunk):
            out.append([{ENGINE: backend, PASS: p,
                         START: start_row.get((k, j), start_row[(k, j0)]), OMEGA: float(om)}
                        for j, om in enumerate(seq[j0:j0 + chunk], start=j0)])
    return out


def run_comparison(truth: Scenario, engines: Sequence[tuple[str, Scenario]],
                   settings: OrbitSettings = CI, *, executor: str | distributed.Client = "local",
                   workers: int | None = None,
                   store_root: str | os.PathLike[str] | None = None,
                   resume: bool = False) -> tuple[OrbitDiagram, list[OrbitDiagram], float]:
    """The reference's diagram of ``truth`` and each engine's (``engines``: (backend, its
    scenario with the validation overrides)), see the module docstring; also the wall time
    (s) of the engines' sweep.

    ``executor``: ``"local"`` (``workers`` processes, default :func:`default_workers`),
    ``"serial"``, ``"dask://HOST:PORT"`` or a ``distributed.Client``. ``store_root``: folder
    of the per-point stores (None: temporary, discarded); ``resume``: continue the stored
    sweeps of this very request instead of recomputing them."""
    how = _Execution(executor, workers, store_root, resume)
    settled = reference_starts(truth, settings)
    n = settings.num
    ref_ctx = ChainContext(((REFERENCE, truth),), tuple(map(tuple, settled)), settings)
    ref_groups = _groups(REFERENCE, settings, n, {(0, 0): 0, (1, 0): 1})
    chains, stored, computed = _run(f"{truth.full_name}-reference", ref_ctx, ref_groups, how,
                                    "orbit diagram reference")
    ref = _diagram(REFERENCE, truth, settings, chains, stored, settled, computed)
    if not engines:
        return ref, [], 0.0
    # engine chains, and an engine's omega after a gap, start where the reference's pass
    # started that omega
    chunk = settings.chunk_size
    rows: dict[tuple[int, int], int] = {}
    starts: list[np.ndarray] = []
    for k, p in enumerate(PASSES):
        for j in range(n):
            i = j if p == "up" else n - 1 - j
            rows[(k, j)] = len(starts)
            starts.append(ref.start_states[k, i])
    eng_ctx = ChainContext(tuple((b, sc) for b, sc in engines), tuple(map(tuple, starts)),
                           settings, restart_after_gap=True)
    groups = [g for b, _ in engines for g in _groups(b, settings, chunk, rows)]
    t0 = time.perf_counter()
    chains, stored, computed = _run(f"{truth.full_name}-engines", eng_ctx, groups, how,
                                    "orbit diagrams " + ", ".join(b for b, _ in engines))
    wall = time.perf_counter() - t0
    diagrams = [_diagram(b, sc, settings, chains, stored, np.array(starts), computed)
                for b, sc in engines]
    return ref, diagrams, wall


@dataclass
class OrbitComparison:
    """Per pass (rows, ``PASSES``) and omega (columns): the agreement of an engine's diagram
    with the reference's. ``distance_*`` (m) are NaN where either side is a gap; periods
    are -1 for a gap; ``verdicts`` (:mod:`.orbit_verdict`) per pass, ``omega_verdicts``
    over both passes."""

    backend: str
    scenario: str
    settings: OrbitSettings
    omegas: np.ndarray
    period_ref: np.ndarray
    period_eng: np.ndarray
    distance_mean: np.ndarray
    distance_hausdorff: np.ndarray
    verdicts: np.ndarray
    omega_verdicts: np.ndarray
    wall_ref: float
    wall_eng: float
    ref: OrbitDiagram | None = field(default=None, repr=False)
    eng: OrbitDiagram | None = field(default=None, repr=False)

    @property
    def gap_ref(self) -> np.ndarray:
        return self.period_ref < 0

    @property
    def gap_eng(self) -> np.ndarray:
        return self.period_eng < 0

    def disagreeing_omegas(self) -> np.ndarray:
        """The omegas (rad/s) whose verdict is disagree."""
        return self.omegas[self.omega_verdicts == DISAGREE]

    def period_one_missing(self) -> float:
        """The share of (pass, omega) in :data:`.orbit_presets.PERIOD_ONE_RANGE` where a side
        does not detect period 1 (0: period 1 on both sides everywhere there; NaN: no omega of
        the grid lies there)."""
        lo, hi = PERIOD_ONE_RANGE
        inside = (self.omegas >= lo - 1e-9) & (self.omegas <= hi + 1e-9)
        if not inside.any():
            return math.nan
        one = (self.period_ref == 1) & (self.period_eng == 1)
        return float(1.0 - np.mean(one[:, inside]))

    def metrics(self) -> dict[str, float]:
        """Gated numbers: median and largest set distance (m) over the (pass, omega) both
        sides ran, the number of (pass, omega) whose detected period differs and of
        one-sided gaps, the omegas that disagree, and the share of (pass, omega) over 8.0-8.2
        without period 1 on both sides."""
        both = ~self.gap_ref & ~self.gap_eng
        d = self.distance_mean[both]
        return {
            "orbit_distance_median": float(np.median(d)) if d.size else math.nan,
            "orbit_distance_max": float(np.max(d)) if d.size else math.nan,
            "orbit_period_mismatch": float(np.count_nonzero(
                both & (self.period_ref != self.period_eng))),
            "orbit_gap_mismatch": float(np.count_nonzero(self.gap_ref != self.gap_eng)),
            "orbit_disagree": float(np.count_nonzero(self.omega_verdicts == DISAGREE)),
            "orbit_period_one_missing": self.period_one_missing(),
            "wall_time": self.wall_eng,
        }


def compare_orbit_diagrams(ref: OrbitDiagram, eng: OrbitDiagram, scenario: str = "",
                           settings: OrbitSettings = CI, wall_eng: float | None = None
                           ) -> OrbitComparison:
    """Distances and verdicts of ``eng`` against ``ref`` (same grid)."""
    from pendulab.analysis.periods import set_distance

    n = ref.omegas.size
    if eng.omegas.size != n or not np.allclose(eng.omegas, ref.omegas):
        raise ValueError("orbit diagrams over different omega grids")
    shape = (len(PASSES), n)
    dm, dh = np.full(shape, np.nan), np.full(shape, np.nan)
    verdicts = np.empty(shape, dtype=object)
    for k in range(len(PASSES)):
        for i in range(n):
            a, b = ref.points[k][i], eng.points[k][i]
            if a is not None and b is not None:
                d = set_distance(a, b)
                dm[k, i], dh[k, i] = d.mean, d.hausdorff
            verdicts[k, i] = pass_verdict(int(ref.periods[k, i]), int(eng.periods[k, i]),
                                          dm[k, i], ref.l1[k][i], eng.l1[k][i])
    per_omega = np.array([omega_verdict(list(verdicts[:, i])) for i in range(n)],
                         dtype=object)
    return OrbitComparison(eng.backend, scenario, settings, ref.omegas, ref.periods.copy(),
                           eng.periods.copy(), dm, dh, verdicts, per_omega, ref.cpu_s,
                           eng.cpu_s if wall_eng is None else wall_eng, ref, eng)
