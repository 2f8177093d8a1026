"""An engine's branch continued along the reference's: the reference branch is the predictor,
the engine's own period map the corrector.

An engine's period-1 orbit lies ~1e-5 from the reference's and its multipliers within ~1e-3,
so the reference branch (exact monodromies, 50 ms per orbit) says where the engine's branch
goes far better than a secant from the engine's last orbits does. The engine therefore needs
no step control of its own: it is corrected at a subset of the reference's orbits
(:func:`tracked_indices`: one every ``spacing`` of arclength in ``(y, p)``, and every orbit
next to a change of a reference test function's sign or of its stability), each

* predicted at the reference's orbit plus the engine's last offset from its reference orbit,
* corrected by pseudo-arclength Newton on the hyperplane through the prediction normal to the
  reference's tangent (the range's end orbits at fixed ``p``), by the chord method with the
  reference's exact derivatives there (state-only engine runs; should that not converge, with
  the engine's own finite-difference derivatives where it stopped, then with the engine's
  last orbit's), then
* evaluated once with derivatives (the finite-difference monodromy: 8 + 1 runs in one batch,
  :mod:`.engine_runs`) for its multipliers and tangent.

Bifurcations are located between consecutive engine orbits whose test functions change sign,
as :func:`.arclength.continue_branch` does, with the engine's own derivatives: wherever the
engine puts them, not where the reference does. An orbit whose correction fails ends the
branch with status ``tracking_failed``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .arclength import Accepted, Branch, ContinuationSettings, branch_tangent
from .bifurcations import locate_bifurcations
from .floquet import is_stable, multipliers, test_values
from .period_map import PeriodMap
from .shooting import NewtonResult, correct_on_branch

__all__ = ["tracked_indices", "track_branch", "DEFAULT_SPACING"]

#: Arclength in ``(y, p)`` between tracked engine orbits away from bifurcations; the
#: reference's own steps are at most 0.03 on the Fig. 9 branch.
DEFAULT_SPACING = 0.1


def _changes(reference: Branch, zero_tol: float) -> np.ndarray:
    """Indices i where a test function's sign or the stability differs from orbit i to i+1."""
    tests = np.where(np.abs(reference.tests) > zero_tol, np.sign(reference.tests), 0.0)
    flips = np.any(tests[1:] != tests[:-1], axis=1) | (reference.stable[1:]
                                                       != reference.stable[:-1])
    return np.flatnonzero(flips)


def tracked_indices(reference: Branch, spacing: float = DEFAULT_SPACING, *,
                    zero_tol: float = 1e-9, margin: int = 1) -> list[int]:
    """The reference orbits an engine is corrected at: the first and the last, at most
    ``spacing`` of arclength in ``(y, p)`` apart (unless one reference step is longer), and
    the ``margin + 1`` orbits on each side of every change of a test function's sign or of
    stability (an engine's event lies near the reference's, and two close events need their
    own bracket each)."""
    m = reference.p.size
    if m == 0:
        return []
    X = np.column_stack((reference.y, reference.p))
    gaps = np.linalg.norm(np.diff(X, axis=0), axis=1)
    keep = {0, m - 1}
    run = 0.0
    for i in range(1, m - 1):
        run += gaps[i - 1]
        if run + gaps[i] > spacing * (1.0 + 1e-9):  # the next orbit would lie too far
            keep.add(i)
            run = 0.0
    for i in _changes(reference, zero_tol):
        keep.update(range(max(0, i - margin), min(m, i + margin + 2)))
    return sorted(keep)


def _arclength(reference: Branch, i: int, j: int) -> float:
    X = np.column_stack((reference.y[i:j + 1], reference.p[i:j + 1]))
    return float(np.linalg.norm(np.diff(X, axis=0), axis=1).sum())


def _correct(engine_map: PeriodMap, X_pred: np.ndarray, border: np.ndarray,
             chords: list, tol: float) -> NewtonResult:
    """The first converged correction with each of ``chords`` in turn (derivatives to
    iterate with); after a chord that did not converge, the engine's own derivatives at its
    last iterate (its finite-difference monodromy) serve as the next chord."""
    res = None
    for chord in chords:
        res = correct_on_branch(engine_map, X_pred, border, tol=tol, max_iter=5,
                                max_step=1e3, chord=chord)
        if res.converged:
            return res
        if res.value is not None:  # the engine's derivatives where that chord stopped
            res = correct_on_branch(engine_map, X_pred, border, tol=tol, max_iter=5,
                                    max_step=1e3, chord=res.value)
            if res.converged:
                return res
    return res


def track_branch(engine_map: PeriodMap, reference: Branch, reference_map: PeriodMap, *,
                 settings: ContinuationSettings, spacing: float = DEFAULT_SPACING,
                 history: list[Accepted] | None = None,
                 on_accept: Callable[[Accepted], None] | None = None,
                 on_point: Callable[[float], None] | None = None) -> Branch:
    """The engine's branch of ``engine_map`` along ``reference`` (a branch of
    ``reference_map``, tangents included), corrected at :func:`tracked_indices`.

    ``history``: the orbits a killed run accepted, in order (continued after the last without
    recomputing any); ``on_accept``: called with each orbit this call accepts."""
    cfg = settings
    picks = tracked_indices(reference, spacing, zero_tol=cfg.zero_tol)
    n = reference.y.shape[1]
    done = list(history or [])
    points = [a.result for a in done]
    tangents = [a.tangent for a in done]
    bifurcations = [b for a in done for b in a.bifurcations]
    mus = [multipliers(r.value.monodromy) for r in points]
    status, message = reference.status, reference.message
    e_p = np.eye(n + 1)[-1]
    for k in range(len(done), len(picks)):
        i = picks[k]
        y_ref, p_ref, t_ref = reference.y[i], float(reference.p[i]), reference.tangents[i]
        offset = points[-1].y - reference.y[picks[k - 1]] if points else np.zeros(n)
        X_pred = np.append(y_ref + offset, p_ref)
        # the range's ends at their own parameter; elsewhere normal to the reference branch
        border = e_p if i in (0, reference.p.size - 1) else t_ref
        # the reference's exact derivatives here, else the engine's at its last orbit
        chords = [reference_map(y_ref, p_ref)] + ([points[-1].value] if points else [])
        res = _correct(engine_map, X_pred, border, chords, cfg.newton_tol)
        if not res.converged:
            status = "tracking_failed"
            message = (f"no engine orbit next to the reference's at p = {p_ref}: "
                       f"{res.status.value} {res.message}")
            break
        mu = multipliers(res.value.monodromy)
        tangent = branch_tangent(res.value, t_ref, 1.0)
        found = []
        if points:
            found = locate_bifurcations(
                engine_map, np.append(points[-1].y, points[-1].p), np.append(res.y, res.p),
                mus[-1], mu, len(points) - 1, period=reference.period,
                zero_tol=cfg.zero_tol, stability_tol=cfg.stability_tol,
                location_tol=cfg.location_tol, newton_tol=cfg.newton_tol,
                chord=points[-1].value)
        bifurcations += found
        points.append(res)
        tangents.append(tangent)
        mus.append(mu)
        last = k == len(picks) - 1
        gap = 0.0 if last else _arclength(reference, i, picks[k + 1])
        if on_accept is not None:
            on_accept(Accepted(res, tangent, gap, tuple(found), status if last else None))
        if on_point is not None:
            on_point(res.p)
    if not points:
        return Branch(np.empty(0), np.empty((0, n)), np.empty((0, n), complex),
                      np.empty(0, bool), np.empty((0, 3)), [], status, reference.period,
                      message, np.empty((0, n + 1)))
    mu_arr = np.array(mus)
    return Branch(np.array([r.p for r in points]), np.array([r.y for r in points]), mu_arr,
                  np.array([is_stable(m, cfg.stability_tol) for m in mu_arr]),
                  np.array([test_values(m) for m in mu_arr]), bifurcations, status,
                  reference.period, message, np.array(tangents))
