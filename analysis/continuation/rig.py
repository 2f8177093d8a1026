"""Continuation of the rig's period-k orbit in one scalar scenario key on the reference.

The first orbit is seeded where the scenario's own value of the key lies (clipped into the
range): a brute-force transient of ``sweep.periods`` forcing periods from the scenario's
initial state at its own tolerances, then Newton on the period-k map at the tight continuation
tolerances. From the seed the branch is continued down to the range's lower end and up to its
upper end (each half may roam the whole range after a fold), and the two halves are joined
at the seed, the lower one reversed.

On an engine (``backend`` other than "reference") the period map is
:class:`.engine_map.EnginePeriodMap` (finite-difference monodromy). By default
(``engine_spacing`` a number) the reference's branch is continued first and the engine's is
corrected along it (:mod:`.engine_branch`: the reference predicts, one engine orbit every
``engine_spacing`` of arclength and next to every reference event, the engine locating its own
events). With ``engine_spacing=None`` the engine runs its own pseudo-arclength continuation
from the reference's orbit at the seed parameter, corrected by Newton on the engine's map (the
engine's own transient would cost thousands of engine periods), at the reference's step
control. Newton and location tolerances follow the engine's noise
(:func:`.engine_map.engine_newton_tol`). ``runner`` sends the independent runs of each
finite-difference monodromy to the engine (:mod:`.engine_runs`, e.g. worker processes).
A :class:`.store.BranchStore` keeps every accepted orbit; a resumed run reads them back.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..stroboscopic import stroboscopic_map
from .arclength import Branch, ContinuationSettings, _empty, continue_branch
from .engine_branch import DEFAULT_SPACING, track_branch
from .floquet import is_stable, multipliers, test_values
from .period_map import IteratedMap
from .rig_map import RigPeriodMap
from .shooting import NewtonResult, correct_on_branch, solve_orbit

if TYPE_CHECKING:
    from .engine_runs import RunBatch
    from .store import BranchStore

__all__ = ["RigContinuation", "continue_rig", "scenario_value"]


def scenario_value(scenario, key: str) -> float:
    """The scenario's value of a dotted key, e.g. ``excitation.omega``."""
    obj = scenario
    for part in key.split("."):
        obj = getattr(obj, part)
    return float(obj)


@dataclass
class RigContinuation:
    """A continued rig branch with how it was made: the seed's parameter, its Newton status,
    the tolerances and the wall time (s); ``n_rhs``: right-hand-side evaluations (reference)
    or one-period engine runs (engines); ``resumed``: orbits read back from a store."""

    branch: Branch
    key: str
    seed: float
    seed_status: str
    rtol: float
    atol: float
    wall_s: float
    n_rhs: int
    backend: str = "reference"
    resumed: int = 0
    n_maps: int = 0  # period-map evaluations with the monodromy


def _single(orbit, period: int, settings: ContinuationSettings) -> Branch:
    """The one-orbit branch of a seed on the range's end."""
    mu = multipliers(orbit.value.monodromy)
    return Branch(np.array([orbit.p]), orbit.y[None, :], mu[None, :],
                  np.array([is_stable(mu, settings.stability_tol)]), test_values(mu)[None, :],
                  [], "completed", period, "", np.zeros((1, orbit.y.size + 1)))


def _join(lower: Branch, upper: Branch) -> Branch:
    """``lower`` (continued downwards from the seed) reversed, then ``upper`` without its
    first orbit (the seed again)."""
    def cat(a, b):
        return np.concatenate((a[::-1], b[1:]))

    # the lower half may turn at a fold and leave through the upper end: still complete
    done = lower.status == "completed" or (lower.status == "left_range"
                                           and lower.p[-1] == upper.p[-1])
    status = upper.status if done else lower.status
    return Branch(cat(lower.p, upper.p), cat(lower.y, upper.y),
                  cat(lower.multipliers, upper.multipliers), cat(lower.stable, upper.stable),
                  cat(lower.tests, upper.tests),
                  sorted(lower.bifurcations, key=lambda b: b.p)
                  + sorted(upper.bifurcations, key=lambda b: b.p),
                  status, upper.period, "; ".join(filter(None, (lower.message, upper.message))),
                  cat(-lower.tangents, upper.tangents))


def engine_settings(fd_noise: float, settings: ContinuationSettings) -> ContinuationSettings:
    """The continuation settings on an engine whose period map has noise ``fd_noise``: Newton
    to :func:`.engine_map.engine_newton_tol` by the chord method (one monodromy, 9 runs, per
    orbit), locations to 1e-6 in arclength (a finite-difference monodromy carries
    ~sqrt(noise) of error: tighter is noise), test values below 1e-6 without a sign."""
    from .engine_map import engine_newton_tol

    tol = engine_newton_tol(fd_noise)
    return dataclasses.replace(settings, newton_tol=max(settings.newton_tol, tol),
                               location_tol=max(settings.location_tol, 1e-6),
                               zero_tol=max(settings.zero_tol, 1e-6), chord=True)


def _seed_orbit(scenario, key: str, seed: float, period: int, settings: ContinuationSettings,
                rtol: float, atol: float) -> tuple[NewtonResult | None, str, str]:
    """The reference's period-k orbit at ``seed`` from a brute-force transient:
    (result or None, status, message)."""
    one_period = RigPeriodMap(scenario, key, rtol=rtol, atol=atol)
    period_map = one_period if period == 1 else IteratedMap(one_period, period)
    seeded = scenario.replace(**{key: seed})
    n = int(seeded.sweep.periods)
    transient = stroboscopic_map(seeded, periods=n, record_from=n - period)
    if not transient.completed:
        return None, transient.status, (f"the transient at {key} = {seed} ended with "
                                        f"{transient.status!r}")
    first = solve_orbit(period_map, transient.y_final, seed, tol=settings.newton_tol)
    if not first.converged:
        return None, first.status.value, (f"Newton at {key} = {seed}: {first.status.value} "
                                          f"{first.message}")
    return first, first.status.value, ""


def continue_rig(scenario, key: str, start: float, stop: float, *, period: int = 1,
                 rtol: float = 1e-10, atol: float = 1e-10,
                 settings: ContinuationSettings | None = None,
                 on_point: Callable[[float], None] | None = None,
                 backend: str = "reference", fd_noise: float | None = None,
                 store: BranchStore | None = None,
                 engine_spacing: float | None = DEFAULT_SPACING,
                 runner: RunBatch | None = None) -> RigContinuation:
    """The period-``period`` branch of ``scenario`` in ``key`` over [start, stop] on
    ``backend`` (engines: finite-difference monodromies, ``fd_noise`` overriding the engine's
    measured period-map noise, ``engine_spacing`` and ``runner`` as in the module
    docstring); ``store`` keeps and resumes the accepted orbits."""
    begin = time.perf_counter()
    settings = settings or ContinuationSettings(ds=0.01, ds_max=0.03)
    lo, hi = min(start, stop), max(start, stop)
    seed = float(np.clip(scenario_value(scenario, key), lo, hi))
    if backend == "reference":
        one_period = RigPeriodMap(scenario, key, rtol=rtol, atol=atol)
    else:
        from .engine_map import EnginePeriodMap

        one_period = EnginePeriodMap(scenario, key, backend, fd_noise=fd_noise, runner=runner)
    period_map = one_period if period == 1 else IteratedMap(one_period, period)
    if backend != "reference" and engine_spacing is not None:
        return _tracked(scenario, key, start, stop, period, rtol, atol, settings, on_point,
                        one_period, period_map, store, engine_spacing, begin)

    def cost() -> int:
        return int(getattr(one_period, "n_rhs", getattr(one_period, "n_runs", 0)))

    def ended(status: str, message: str) -> RigContinuation:
        return RigContinuation(_empty(8, "seed_failed", message, period), key, seed, status,
                               rtol, atol, time.perf_counter() - begin, cost(), backend, 0,
                               one_period.n_maps)

    first = store.seed() if store is not None else None
    if first is None:
        first, status, message = _seed_orbit(scenario, key, seed, period, settings, rtol, atol)
        if first is None:
            return ended(status, message)
        if backend != "reference":
            settings = engine_settings(one_period.fd_noise, settings)
            # the chord method with the reference's monodromy: a few state-only engine runs
            first = correct_on_branch(period_map, np.append(first.y, seed),
                                      np.eye(first.y.size + 1)[-1], tol=settings.newton_tol,
                                      max_iter=10, max_step=1e3, chord=first.value)
            if not first.converged:
                return ended(first.status.value, f"Newton on {backend} at {key} = {seed}: "
                             f"{first.status.value} {first.message}")
        if store is not None:
            store.write_seed(first)
    elif backend != "reference":
        settings = engine_settings(one_period.fd_noise, settings)

    halves = []
    for half, end in enumerate((lo, hi)):
        if end == seed:
            halves.append(_single(first, period, settings))
            continue
        history = store.history(half) if store is not None else None
        on_accept = store.writer(half, len(history)) if store is not None else None
        halves.append(continue_branch(period_map, first.y, seed, end, period=period,
                                      settings=settings, start=first, bounds=(lo, hi),
                                      on_point=on_point, history=history or None,
                                      on_accept=on_accept))
    return RigContinuation(_join(*halves), key, seed, first.status.value, rtol, atol,
                           time.perf_counter() - begin, cost(), backend,
                           store.resumed if store is not None else 0, one_period.n_maps)


def _tracked(scenario, key: str, start: float, stop: float, period: int, rtol: float,
             atol: float, settings: ContinuationSettings, on_point, one_period, period_map,
             store: BranchStore | None, spacing: float, begin: float) -> RigContinuation:
    """The engine's branch along the reference's (:func:`.engine_branch.track_branch`); the
    reference branch is recomputed on resume (it is deterministic: the same orbits)."""
    reference = continue_rig(scenario, key, start, stop, period=period, rtol=rtol, atol=atol,
                             settings=settings)
    ref_one = RigPeriodMap(scenario, key, rtol=rtol, atol=atol)
    ref_map = ref_one if period == 1 else IteratedMap(ref_one, period)
    history = store.history(0) if store is not None else []
    on_accept = store.writer(0, len(history)) if store is not None else None
    branch = track_branch(period_map, reference.branch, ref_map,
                          settings=engine_settings(one_period.fd_noise, settings),
                          spacing=spacing, history=history, on_accept=on_accept,
                          on_point=on_point)
    return RigContinuation(branch, key, reference.seed, reference.seed_status, rtol, atol,
                           time.perf_counter() - begin, int(one_period.n_runs),
                           one_period.backend, store.resumed if store is not None else 0,
                           one_period.n_maps)
