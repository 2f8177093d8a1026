"""Pseudo-arclength continuation of a branch of fixed points of a period map.

Predictor: a step ``ds`` along the unit tangent of the branch in ``(y, p)``. Corrector: Newton
on the hyperplane normal to the tangent (:func:`.shooting.correct_on_branch`), which passes
folds, where the parameter turns back, without special handling. Step control: halve on a
failed correction or a tangent turning more than ``max_turn``; grow by 1.5 when the corrector
needed at most 3 evaluations. The branch ends when it leaves the parameter range
``[p_start, p_stop]`` (the last orbit sits exactly on the boundary crossed; status "completed"
at ``p_stop``, "left_range" when a fold turned it back through ``p_start``), when ``ds`` falls
below ``ds_min`` ("step_too_small") or after ``max_steps`` ("max_steps").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .bifurcations import Bifurcation, locate_bifurcations
from .floquet import is_stable, multipliers, test_values
from .period_map import MapValue, PeriodMap
from .shooting import NewtonResult, correct_on_branch, solve_orbit

__all__ = ["Accepted", "Branch", "ContinuationSettings", "continue_branch", "branch_tangent"]


@dataclass(frozen=True)
class ContinuationSettings:
    """Step control and tolerances (ds in the Euclidean norm of ``(y, p)``)."""

    ds: float = 0.02
    ds_min: float = 1e-6
    ds_max: float = 0.1
    max_steps: int = 2000
    max_turn: float = 0.5  # rad between successive tangents
    newton_tol: float = 1e-10
    location_tol: float = 1e-9  # in arclength, which bounds the error in the parameter
    zero_tol: float = 1e-9  # test values below this carry no sign
    stability_tol: float = 1e-8
    # correct with the last orbit's derivatives and evaluate the monodromy once per orbit
    # (maps with a cheap state_map and a costly monodromy: engines)
    chord: bool = False


@dataclass
class Branch:
    """A continued branch of period-k orbits.

    p: parameter of each orbit, shape (m,); y: state at phase 0, shape (m, n);
    multipliers: Floquet multipliers, complex, shape (m, n), by decreasing modulus;
    stable: shape (m,); tests: (fold, period_doubling, neimark_sacker) test values, (m, 3);
    bifurcations: located events in branch order; status: why the branch ended;
    period: the period multiple k.
    """

    p: np.ndarray
    y: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    tests: np.ndarray
    bifurcations: list[Bifurcation]
    status: str
    period: int = 1
    message: str = ""
    tangents: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]

    @property
    def ok(self) -> bool:
        return self.status == "completed"


@dataclass(frozen=True)
class Accepted:
    """One accepted orbit with what the continuation needs to go on from it (a store keeps
    these, and ``continue_branch(history=...)`` resumes after the last).

    result: the converged Newton solve (its ``value`` holds the monodromy); tangent: the unit
    tangent there; ds: the step to take next; bifurcations: those located between the previous
    orbit and this one; status: why the branch ended at this orbit (None: it goes on).
    """

    result: NewtonResult
    tangent: np.ndarray
    ds: float
    bifurcations: tuple[Bifurcation, ...] = ()
    status: str | None = None


def branch_tangent(value: MapValue, previous: np.ndarray | None, direction: float) -> np.ndarray:
    """Unit null vector of ``[M - I, dP/dp]``, oriented along ``previous`` (or, at the start,
    towards increasing ``direction * p``)."""
    n = value.state.size
    A = np.column_stack((value.monodromy - np.eye(n), value.parameter_derivative))
    if previous is not None:
        try:
            t = np.linalg.solve(np.vstack((A, previous)), np.append(np.zeros(n), 1.0))
        except np.linalg.LinAlgError:
            t = np.linalg.svd(A)[2][-1]
        t /= np.linalg.norm(t)
        return t if t @ previous >= 0 else -t
    t = np.linalg.svd(A)[2][-1]
    return t if t[-1] * direction >= 0 else -t


def _empty(n: int, status: str, message: str, k: int) -> Branch:
    return Branch(np.empty(0), np.empty((0, n)), np.empty((0, n), complex), np.empty(0, bool),
                  np.empty((0, 3)), [], status, k, message, np.empty((0, n + 1)))


def continue_branch(period_map: PeriodMap, y0: np.ndarray, p_start: float, p_stop: float, *,
                    period: int = 1, settings: ContinuationSettings | None = None,
                    start: NewtonResult | None = None, tangent: np.ndarray | None = None,
                    bounds: tuple[float, float] | None = None,
                    on_point: Callable[[float], None] | None = None,
                    history: list[Accepted] | None = None,
                    on_accept: Callable[[Accepted], None] | None = None) -> Branch:
    """Continue the orbit of ``period_map`` through the guess ``y0`` from ``p_start`` to
    ``p_stop``; ``start``/``tangent`` resume from a known orbit (branch switching);
    ``bounds`` widens the parameter range the branch may roam after a fold (default
    ``[p_start, p_stop]``; it must contain both). ``history``: the orbits a killed run
    accepted (first: the start), continued after the last without recomputing any;
    ``on_accept``: called with every orbit accepted by this call (the start included)."""
    cfg = settings or ContinuationSettings()
    y0 = np.asarray(y0, dtype=float)
    n = y0.size
    direction = 1.0 if p_stop >= p_start else -1.0
    lo, hi = bounds if bounds is not None else (min(p_start, p_stop), max(p_start, p_stop))
    if history:
        points = [a.result for a in history]
        tangents = [a.tangent for a in history]
        bifurcations = [b for a in history for b in a.bifurcations]
        ds = history[-1].ds
    else:
        first = start or solve_orbit(period_map, y0, p_start, tol=cfg.newton_tol)
        if not first.converged:
            return _empty(n, "initial_orbit_failed",
                          f"no orbit at p = {p_start}: {first.status.value} {first.message}",
                          period)
        points, tangents = [first], [branch_tangent(first.value, tangent, direction)]
        bifurcations, ds = [], cfg.ds
        if on_accept is not None:
            on_accept(Accepted(first, tangents[0], ds))
    t = tangents[-1]
    mus = [multipliers(r.value.monodromy) for r in points]
    taus = [test_values(m) for m in mus]
    status, message = "max_steps", ""
    ended = history[-1].status if history else None
    for _ in range(0 if ended else cfg.max_steps - len(points) + 1):
        X = np.append(points[-1].y, points[-1].p)
        res = correct_on_branch(period_map, X + ds * t, t, tol=cfg.newton_tol,
                                max_step=max(10 * ds, 1e-3),
                                chord=points[-1].value if cfg.chord else None)
        t_new = branch_tangent(res.value, t, direction) if res.converged else None
        if t_new is None or np.arccos(np.clip(t_new @ t, -1.0, 1.0)) > cfg.max_turn:
            ds *= 0.5
            if ds < cfg.ds_min:
                status = "step_too_small"
                message = f"ds < {cfg.ds_min} at p = {points[-1].p}: {res.status.value}"
                break
            continue
        boundary = hi if res.p > hi else lo if res.p < lo else None
        if boundary is not None:
            # Land the last orbit on the boundary crossed: Newton at fixed p from the secant.
            w = (boundary - points[-1].p) / (res.p - points[-1].p)
            guess = points[-1].y + w * (res.y - points[-1].y)
            end = solve_orbit(period_map, guess, boundary, tol=cfg.newton_tol,
                              chord=res.value if cfg.chord else None)
            if end.converged:
                res, t_new = end, branch_tangent(end.value, t, direction)
        mu = multipliers(res.value.monodromy)
        tau = test_values(mu)
        X_new = np.append(res.y, res.p)
        found = locate_bifurcations(period_map, X, X_new, mus[-1], mu, len(points) - 1,
                                    period=period, zero_tol=cfg.zero_tol,
                                    stability_tol=cfg.stability_tol,
                                    location_tol=cfg.location_tol, newton_tol=cfg.newton_tol,
                                    chord=points[-1].value if cfg.chord else None)
        bifurcations += found
        points.append(res)
        tangents.append(t_new)
        mus.append(mu)
        taus.append(tau)
        t = t_new
        if boundary is None and res.iterations <= 3:
            ds = min(ds * 1.5, cfg.ds_max)
        end = None if boundary is None else "completed" if boundary == p_stop else "left_range"
        if on_accept is not None:
            on_accept(Accepted(res, t_new, ds, tuple(found), end))
        if on_point is not None:
            on_point(res.p)
        if end is not None:
            status = end
            break
    if ended:
        status = ended
    mu_arr = np.array(mus)
    return Branch(np.array([r.p for r in points]), np.array([r.y for r in points]), mu_arr,
                  np.array([is_stable(m, cfg.stability_tol) for m in mu_arr]), np.array(taus),
                  bifurcations, status, period, message, np.array(tangents))
