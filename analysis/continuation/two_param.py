"""Two-parameter continuation of a fold, period-doubling or Neimark-Sacker point: the curve in
``(p1, p2)`` along which the period-k orbit keeps that bifurcation.

The defining systems are minimally augmented (Govaerts, *Numerical Methods for Bifurcations of
Dynamical Equilibria*, 2000; as in MatCont's map continuation): with ``M`` the monodromy,

* fold: ``A = M - I``; period doubling: ``A = M + I``. The bordered system
  ``[[A, b], [c^T, 0]] [v; g] = [0; 1]`` gives a scalar ``g`` that vanishes exactly where ``A``
  is singular, and is regular there when the zero eigenvalue is simple;
* Neimark-Sacker: ``A = M^2 - 2 kappa M + I`` with the extra unknown ``kappa = cos theta``
  (the pair ``e^{+-i theta}`` are roots of ``z^2 - 2 kappa z + 1``), bordered by two columns
  and rows: ``[[A, B], [C^T, 0]] [V; G] = [0; I_2]``; two of the four entries of ``G`` are the
  conditions (the pair with the best-conditioned Jacobian at the start, as MatCont chooses).

Unknowns ``Z = (y, p1, p2[, kappa])``, equations ``P(y, p1, p2) - y = 0`` and ``g = 0``: one
more unknown than equations, continued by pseudo-arclength like a branch
(:mod:`.arclength`). The borders are refreshed at every accepted point from the singular
vectors of ``A`` (so ``g`` stays well scaled). The Jacobian's ``g`` rows are forward
differences of ``g`` (``n + 2`` extra map evaluations per Newton step), its ``dP/dp2`` a
forward difference of the map in ``p2``; the residual itself is exact, so the curve is located
to the map's accuracy.

The maps come as a family ``p2 -> PeriodMap`` in ``p1`` (:data:`MapFamily`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .bifurcations import Bifurcation
from .floquet import crossing_pair, multipliers
from .period_map import IteratedMap, MapValue, PeriodMap, PeriodMapError

__all__ = ["MapFamily", "CurveSettings", "BifurcationCurve", "continue_bifurcation_curve"]

#: p2 -> the one-period map in p1 at that p2
MapFamily = Callable[[float], PeriodMap]


@dataclass(frozen=True)
class CurveSettings:
    """Step control (Euclidean in ``(y, p1, p2[, kappa])``) and tolerances of a curve."""

    ds: float = 0.02
    ds_min: float = 1e-7
    ds_max: float = 0.2
    max_steps: int = 400
    max_turn: float = 0.5  # rad between successive tangents
    newton_tol: float = 1e-10
    max_iter: int = 10
    fd_rel: float = 1e-6  # forward-difference step, relative to 1 + |z_j|


@dataclass
class BifurcationCurve:
    """A continued curve of one kind of bifurcation.

    kind: fold | period_doubling | neimark_sacker; p1, p2: the parameters along it, (m,);
    y: the orbit at phase 0, (m, n); multipliers: complex, (m, n), by decreasing modulus;
    kappa: cos theta of the Neimark-Sacker pair (NaN otherwise), (m,); status: why it ended
    ("completed" at ``p2_stop``); period: k; evaluations: map evaluations used.
    """

    kind: str
    p1: np.ndarray
    p2: np.ndarray
    y: np.ndarray
    multipliers: np.ndarray
    kappa: np.ndarray
    status: str
    message: str
    period: int
    evaluations: int

    @property
    def ok(self) -> bool:
        return self.status == "completed"


class _System:
    """The minimally augmented system of one kind over a map family (see the module docstring)."""

    def __init__(self, family: MapFamily, kind: str, n: int, period: int, fd_rel: float):
        self.family = family
        self.kind = kind
        self.n = n
        self.period = period
        self.fd_rel = fd_rel
        self.m = 2 if kind == "neimark_sacker" else 1  # defining conditions
        self.B = self.C = None
        self.entries: tuple[tuple[int, int], ...] = ((0, 0),)
        self.evaluations = 0
        self._maps: dict[float, PeriodMap] = {}

    @property
    def size(self) -> int:  # unknowns
        return self.n + 2 + (1 if self.m == 2 else 0)

    def map_at(self, p2: float) -> PeriodMap:
        if p2 not in self._maps:
            if len(self._maps) > 8:
                self._maps.clear()
            base = self.family(p2)
            self._maps[p2] = base if self.period == 1 else IteratedMap(base, self.period)
        return self._maps[p2]

    def value(self, Z: np.ndarray) -> MapValue:
        self.evaluations += 1
        return self.map_at(float(Z[self.n + 1]))(Z[:self.n], float(Z[self.n]))

    def matrix(self, M: np.ndarray, Z: np.ndarray) -> np.ndarray:
        eye = np.eye(self.n)
        if self.kind == "fold":
            return M - eye
        if self.kind == "period_doubling":
            return M + eye
        return M @ M - 2.0 * Z[self.n + 2] * M + eye

    def refresh_borders(self, M: np.ndarray, Z: np.ndarray) -> None:
        """Borders from the singular vectors of A's ``m`` smallest singular values."""
        U, _, Vt = np.linalg.svd(self.matrix(M, Z))
        self.B = U[:, -self.m:]
        self.C = Vt[-self.m:].T

    def conditions(self, M: np.ndarray, Z: np.ndarray) -> np.ndarray:
        m = self.m
        A = self.matrix(M, Z)
        K = np.block([[A, self.B], [self.C.T, np.zeros((m, m))]])
        rhs = np.vstack((np.zeros((self.n, m)), np.eye(m)))
        G = np.linalg.solve(K, rhs)[self.n:]
        return np.array([G[i, j] for i, j in self.entries])

    def residual(self, Z: np.ndarray, value: MapValue) -> np.ndarray:
        return np.concatenate((value.state - Z[:self.n], self.conditions(value.monodromy, Z)))

    def jacobian(self, Z: np.ndarray, value: MapValue, all_entries: bool = False
                 ) -> np.ndarray:
        """Rows: the fixed-point equations, then the conditions (``all_entries``: every entry
        of ``G``, to choose two); columns: the unknowns."""
        n, M = self.n, value.monodromy
        saved = self.entries
        if all_entries:
            self.entries = tuple(itertools.product(range(self.m), repeat=2))
        g0 = self.conditions(M, Z)
        rows_g = np.empty((g0.size, self.size))
        dP2 = None
        for j in range(self.size):
            h = self.fd_rel * (1.0 + abs(Z[j]))
            Zj = Z.copy()
            Zj[j] += h
            if j == n + 2:  # kappa: no map evaluation
                rows_g[:, j] = (self.conditions(M, Zj) - g0) / h
                continue
            vj = self.value(Zj)
            rows_g[:, j] = (self.conditions(vj.monodromy, Zj) - g0) / h
            if j == n + 1:
                dP2 = (vj.state - value.state) / h
        self.entries = saved
        top = np.zeros((n, self.size))
        top[:, :n] = M - np.eye(n)
        top[:, n] = value.parameter_derivative
        top[:, n + 1] = dP2
        return np.vstack((top, rows_g))

    def choose_entries(self, Z: np.ndarray, value: MapValue) -> None:
        """NS: the two entries of G whose rows make the best-conditioned Jacobian."""
        if self.m == 1:
            return
        J = self.jacobian(Z, value, all_entries=True)
        top, rows = J[:self.n], J[self.n:]
        pairs = list(itertools.product(range(2), repeat=2))
        best = max(itertools.combinations(range(4), 2),
                   key=lambda ab: np.linalg.svd(np.vstack((top, rows[list(ab)])),
                                                compute_uv=False)[-1])
        self.entries = (pairs[best[0]], pairs[best[1]])


def _tangent(J: np.ndarray, previous: np.ndarray | None, index: int, direction: float
             ) -> np.ndarray:
    t = np.linalg.svd(J)[2][-1]
    if previous is not None:
        return t if t @ previous >= 0 else -t
    return t if t[index] * direction >= 0 else -t


def _newton(system: _System, Z: np.ndarray, border: np.ndarray, Z_pred: np.ndarray,
            settings: CurveSettings) -> tuple[np.ndarray, MapValue, np.ndarray] | None:
    """(Z, its map value, its Jacobian) on the hyperplane ``border . (Z - Z_pred) = 0``, or
    None when Newton fails."""
    Z = Z.copy()
    last_step = np.inf
    for _ in range(settings.max_iter + 1):
        try:
            value = system.value(Z)
            F = system.residual(Z, value)
            J = system.jacobian(Z, value)
        except (PeriodMapError, np.linalg.LinAlgError):
            return None
        scale = 1.0 + float(np.linalg.norm(Z))
        res = float(np.linalg.norm(F))
        # after a step below tol the residual may sit just above tol (integration noise)
        if res <= settings.newton_tol * scale or (
                last_step <= settings.newton_tol * scale and res <= 1e3 * settings.newton_tol
                * scale):
            return Z, value, J
        try:
            step = np.linalg.solve(np.vstack((J, border)),
                                   -np.append(F, border @ (Z - Z_pred)))
        except np.linalg.LinAlgError:
            return None
        last_step = float(np.linalg.norm(step))
        if not np.isfinite(last_step) or last_step > 1e3 * (1.0 + settings.ds_max):
            return None
        Z += step
    return None


def continue_bifurcation_curve(family: MapFamily, bifurcation: Bifurcation, p2_start: float,
                               p2_stop: float, *, settings: CurveSettings | None = None,
                               on_point: Callable[[float], None] | None = None
                               ) -> BifurcationCurve:
    """The curve of ``bifurcation`` (located on a branch of ``family(p2_start)``) continued in
    ``p2`` from ``p2_start`` to ``p2_stop``; the last point lies on ``p2_stop`` (status
    "completed") unless the curve turns back ("left_range"), Newton fails ever more often
    ("step_too_small") or the steps run out ("max_steps")."""
    cfg = settings or CurveSettings()
    kind = bifurcation.kind
    if kind not in ("fold", "period_doubling", "neimark_sacker"):
        raise ValueError(f"bifurcation kind {kind!r}: fold, period_doubling or "
                         "neimark_sacker")
    n = bifurcation.y.size
    system = _System(family, kind, n, bifurcation.period, cfg.fd_rel)
    Z = np.concatenate((bifurcation.y, [bifurcation.p, p2_start]))
    if system.m == 2:
        pair = crossing_pair(bifurcation.multipliers)
        kappa = float(pair[0].real / abs(pair[0])) if pair is not None else 0.0
        Z = np.append(Z, kappa)
    direction = 1.0 if p2_stop >= p2_start else -1.0
    i2 = n + 1
    lo, hi = min(p2_start, p2_stop), max(p2_start, p2_stop)
    points, values = [], []

    def empty(status: str, message: str) -> BifurcationCurve:
        return BifurcationCurve(kind, np.empty(0), np.empty(0), np.empty((0, n)),
                                np.empty((0, n), complex), np.empty(0), status, message,
                                bifurcation.period, system.evaluations)

    try:
        value = system.value(Z)
    except PeriodMapError as exc:
        return empty("start_failed", str(exc))
    system.refresh_borders(value.monodromy, Z)
    system.choose_entries(Z, value)
    # the start: Newton at fixed p2 (a located point is on the curve only to its tolerance)
    fixed = np.zeros(system.size)
    fixed[i2] = 1.0
    got = _newton(system, Z, fixed, Z, cfg)
    if got is None:
        return empty("start_failed", f"no {kind} point next to p1 = {bifurcation.p} at "
                     f"p2 = {p2_start}")
    Z, value, J = got
    points.append(Z)
    values.append(value)
    t = _tangent(J, None, i2, direction)
    ds = cfg.ds
    status, message = "max_steps", ""
    for _ in range(cfg.max_steps):
        system.refresh_borders(value.monodromy, Z)
        got = _newton(system, Z + ds * t, t, Z + ds * t, cfg)
        t_new = _tangent(got[2], t, i2, direction) if got is not None else None
        if t_new is None or np.arccos(np.clip(t_new @ t, -1.0, 1.0)) > cfg.max_turn:
            ds *= 0.5
            if ds < cfg.ds_min:
                status, message = "step_too_small", f"ds < {cfg.ds_min} at p2 = {Z[i2]}"
                break
            continue
        Z_new, value_new, _ = got
        boundary = hi if Z_new[i2] > hi else lo if Z_new[i2] < lo else None
        if boundary is not None:
            w = (boundary - Z[i2]) / (Z_new[i2] - Z[i2])
            guess = Z + w * (Z_new - Z)
            landed = _newton(system, guess, fixed, np.where(fixed > 0, boundary, guess), cfg)
            if landed is not None:
                Z_new, value_new = landed[0], landed[1]
        Z, value, t = Z_new, value_new, t_new
        points.append(Z)
        values.append(value)
        if on_point is not None:
            on_point(float(Z[i2]))
        if boundary is not None:
            status = "completed" if boundary == p2_stop else "left_range"
            break
        ds = min(ds * 1.5, cfg.ds_max)
    P = np.array(points)
    mus = np.array([multipliers(v.monodromy) for v in values])
    kappa = P[:, n + 2] if system.m == 2 else np.full(len(points), np.nan)
    return BifurcationCurve(kind, P[:, n], P[:, i2], P[:, :n], mus, kappa, status, message,
                            bifurcation.period, system.evaluations)
