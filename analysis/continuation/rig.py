"""Continuation of the rig's period-k orbit in one scalar scenario key on the reference.

The first orbit is seeded where the scenario's own value of the key lies (clipped into the
range): a brute-force transient of ``sweep.periods`` forcing periods from the scenario's
initial state at its own tolerances, then Newton on the period-k map at the tight continuation
tolerances. From the seed the branch is continued down to the range's lower end and up to its
upper end (each half may roam the whole range after a fold), and the two halves are joined
at the seed, the lower one reversed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..stroboscopic import stroboscopic_map
from .arclength import Branch, ContinuationSettings, _empty, continue_branch
from .floquet import is_stable, multipliers, test_values
from .period_map import IteratedMap
from .rig_map import RigPeriodMap
from .shooting import solve_orbit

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
    the tolerances and the wall time (s)."""

    branch: Branch
    key: str
    seed: float
    seed_status: str
    rtol: float
    atol: float
    wall_s: float
    n_rhs: int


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


def continue_rig(scenario, key: str, start: float, stop: float, *, period: int = 1,
                 rtol: float = 1e-10, atol: float = 1e-10,
                 settings: ContinuationSettings | None = None,
                 on_point: Callable[[float], None] | None = None) -> RigContinuation:
    """The period-``period`` branch of ``scenario`` in ``key`` over [start, stop]."""
    begin = time.perf_counter()
    settings = settings or ContinuationSettings(ds=0.01, ds_max=0.03)
    lo, hi = min(start, stop), max(start, stop)
    seed = float(np.clip(scenario_value(scenario, key), lo, hi))
    one_period = RigPeriodMap(scenario, key, rtol=rtol, atol=atol)
    period_map = one_period if period == 1 else IteratedMap(one_period, period)
    seeded = scenario.replace(**{key: seed})
    n = int(seeded.sweep.periods)
    transient = stroboscopic_map(seeded, periods=n, record_from=n - period)
    if not transient.completed:
        branch = _empty(8, "seed_failed", f"the transient at {key} = {seed} ended with "
                        f"{transient.status!r}", period)
        return RigContinuation(branch, key, seed, transient.status, rtol, atol,
                               time.perf_counter() - begin, one_period.n_rhs)
    first = solve_orbit(period_map, transient.y_final, seed, tol=settings.newton_tol)
    if not first.converged:
        branch = _empty(8, "seed_failed", f"Newton at {key} = {seed}: {first.status.value} "
                        f"{first.message}", period)
        return RigContinuation(branch, key, seed, first.status.value, rtol, atol,
                               time.perf_counter() - begin, one_period.n_rhs)
    halves = [
        _single(first, period, settings) if end == seed else
        continue_branch(period_map, first.y, seed, end, period=period, settings=settings,
                        start=first, bounds=(lo, hi), on_point=on_point)
        for end in (lo, hi)]
    return RigContinuation(_join(*halves), key, seed, first.status.value, rtol, atol,
                           time.perf_counter() - begin, one_period.n_rhs)
