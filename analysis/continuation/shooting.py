"""Newton shooting on a period map: the fixed point ``P(y, p) = y``.

Two problems: at a fixed parameter (unknown ``y``, Jacobian ``M - I``) and on a branch (unknowns
``(y, p)``, bordered by the pseudo-arclength condition ``t . (X - X_pred) = 0``). Convergence
and failure are statuses of the returned :class:`NewtonResult`, never exceptions.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from .period_map import MapValue, PeriodMap, PeriodMapError

__all__ = ["NewtonStatus", "NewtonResult", "solve_orbit", "solve_orbit_chord",
           "correct_on_branch"]


class NewtonStatus(StrEnum):
    CONVERGED = "converged"
    MAX_ITERATIONS = "max_iterations"
    SINGULAR = "singular"
    DIVERGED = "diverged"
    MAP_FAILED = "map_failed"


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of one Newton solve.

    y: the last iterate of the state at phase 0; p: its parameter.
    value: the map evaluated at (y, p) (None when the map failed there).
    residual: ``|P(y, p) - y|`` (inf when unknown); iterations: map evaluations used.
    """

    status: NewtonStatus
    y: np.ndarray
    p: float
    value: MapValue | None
    residual: float
    iterations: int
    message: str = ""

    @property
    def converged(self) -> bool:
        return self.status is NewtonStatus.CONVERGED


def _evaluate(period_map: PeriodMap, y: np.ndarray, p: float) -> tuple[MapValue | None, str]:
    try:
        value = period_map(y, p)
    except PeriodMapError as exc:
        return None, str(exc)
    if not value.is_finite():
        return None, f"the period map is not finite at p = {p}"
    return value, ""


def _chord_value(period_map, chord: MapValue, y: np.ndarray, p: float
                 ) -> tuple[MapValue | None, str]:
    """The image by ``period_map.state_map`` with ``chord``'s derivatives."""
    try:
        image = np.asarray(period_map.state_map(y, p), dtype=float)
    except PeriodMapError as exc:
        return None, str(exc)
    if not np.all(np.isfinite(image)):
        return None, f"the period map is not finite at p = {p}"
    return MapValue(image, chord.monodromy, chord.parameter_derivative), ""


def _newton(period_map: PeriodMap, X: np.ndarray, border: np.ndarray | None,
            X_pred: np.ndarray | None, *, tol: float, max_iter: int,
            max_step: float, chord: MapValue | None = None) -> NewtonResult:
    """Newton on ``F(X) = P(y, p) - y`` (plus the border row when ``border`` is given).

    ``chord``: a map value nearby whose derivatives serve every iteration (the chord method,
    for maps with a ``state_map`` whose monodromy is costly, as an engine's); the converged
    point is then evaluated in full once."""
    n = X.size - 1
    X = X.astype(float).copy()
    last_step = np.inf
    use_chord = chord is not None and hasattr(period_map, "state_map")
    for it in range(1, max_iter + 1):
        y, p = X[:n], float(X[n])
        if use_chord:
            value, message = _chord_value(period_map, chord, y, p)
        else:
            value, message = _evaluate(period_map, y, p)
        if value is None:
            return NewtonResult(NewtonStatus.MAP_FAILED, y, p, None, np.inf, it, message)
        r = value.state - y
        res = float(np.linalg.norm(r))
        scale = 1.0 + float(np.linalg.norm(y))
        # The last step being below tol means this evaluation sits on the converged point:
        # integration noise may keep the residual itself just above tol.
        if res <= tol * scale or (last_step <= tol * scale and res <= 1e3 * tol * scale):
            if use_chord:
                value, message = _evaluate(period_map, y, p)
                if value is None:
                    return NewtonResult(NewtonStatus.MAP_FAILED, y, p, None, np.inf, it,
                                        message)
            return NewtonResult(NewtonStatus.CONVERGED, y.copy(), p, value, res, it)
        A = value.monodromy - np.eye(n)
        if border is None:
            lhs, rhs = A, -r
        else:
            lhs = np.vstack((np.column_stack((A, value.parameter_derivative)), border))
            rhs = -np.concatenate((r, [border @ (X - X_pred)]))
        try:
            delta = np.linalg.solve(lhs, rhs)
        except np.linalg.LinAlgError:
            return NewtonResult(NewtonStatus.SINGULAR, y.copy(), p, value, res, it,
                                "singular Newton matrix")
        if border is None:
            delta = np.append(delta, 0.0)
        last_step = float(np.linalg.norm(delta))
        if not np.isfinite(last_step) or last_step > max_step:
            return NewtonResult(NewtonStatus.DIVERGED, y.copy(), p, value, res, it,
                                f"Newton step {last_step:.3g} exceeds {max_step:.3g}")
        X += delta
    y, p = X[:n], float(X[n])
    value, message = _evaluate(period_map, y, p)
    res = float(np.linalg.norm(value.state - y)) if value is not None else np.inf
    return NewtonResult(NewtonStatus.MAX_ITERATIONS, y.copy(), p, value, res, max_iter + 1,
                        message or f"residual {res:.3g} after {max_iter} iterations")


def solve_orbit(period_map: PeriodMap, y0: np.ndarray, p: float, *, tol: float = 1e-10,
                max_iter: int = 20, max_step: float = 1e3,
                chord: MapValue | None = None) -> NewtonResult:
    """The fixed point of ``P(., p)`` nearest (for Newton) the guess ``y0``; ``chord``: the
    derivatives of a nearby orbit to iterate with (see :func:`_newton`)."""
    X = np.append(np.asarray(y0, dtype=float), float(p))
    return _newton(period_map, X, None, None, tol=tol, max_iter=max_iter, max_step=max_step,
                   chord=chord)


def correct_on_branch(period_map: PeriodMap, X_pred: np.ndarray, direction: np.ndarray, *,
                      tol: float = 1e-10, max_iter: int = 8, max_step: float = 1.0,
                      chord: MapValue | None = None) -> NewtonResult:
    """The branch point ``X = (y, p)`` on the hyperplane through ``X_pred`` normal to
    ``direction`` (the pseudo-arclength corrector); ``chord``: the derivatives of a nearby
    orbit to iterate with (see :func:`_newton`; twice the iterations allowed)."""
    X_pred = np.asarray(X_pred, dtype=float)
    return _newton(period_map, X_pred, np.asarray(direction, dtype=float), X_pred, tol=tol,
                   max_iter=max_iter * (2 if chord is not None else 1), max_step=max_step,
                   chord=chord)


def solve_orbit_chord(state_map, y0: np.ndarray, p: float, jacobian: np.ndarray, *,
                      tol: float = 1e-10, max_iter: int = 12) -> NewtonResult:
    """The fixed point of ``state_map(., p)`` (a callable returning ``P(y, p)`` only) by the
    chord method with a fixed ``jacobian`` (an approximation of the monodromy, e.g. the
    reference's at the same parameter for an engine): one map evaluation per iteration,
    linear convergence at the rate of ``|(M_true - jacobian)(jacobian - I)^-1|``. The
    result's ``value`` holds ``jacobian`` as its monodromy (and zero ``dP/dp``)."""
    y = np.asarray(y0, dtype=float).copy()
    n = y.size
    A = np.asarray(jacobian, float) - np.eye(n)
    res = np.inf
    for it in range(1, max_iter + 1):
        try:
            image = np.asarray(state_map(y, p), float)
        except PeriodMapError as exc:
            return NewtonResult(NewtonStatus.MAP_FAILED, y, p, None, np.inf, it, str(exc))
        r = image - y
        res = float(np.linalg.norm(r))
        if not np.isfinite(res):
            return NewtonResult(NewtonStatus.MAP_FAILED, y, p, None, np.inf, it,
                                f"the period map is not finite at p = {p}")
        value = MapValue(image, np.asarray(jacobian, float), np.zeros(n))
        if res <= tol * (1.0 + float(np.linalg.norm(y))):
            return NewtonResult(NewtonStatus.CONVERGED, y.copy(), p, value, res, it)
        try:
            y = y - np.linalg.solve(A, r)
        except np.linalg.LinAlgError:
            return NewtonResult(NewtonStatus.SINGULAR, y.copy(), p, value, res, it,
                                "singular chord matrix")
    return NewtonResult(NewtonStatus.MAX_ITERATIONS, y.copy(), p, None, res, max_iter,
                        f"residual {res:.3g} after {max_iter} chord iterations")
