"""The period map of a generic periodically forced ODE ``y' = f(t, y, p)``.

One call integrates the state, the variational equations ``Phi' = J Phi`` (``Phi(0) = I``) and
the parameter sensitivity ``s' = J s + df/dp`` (``s(0) = 0``) over one forcing period
``T(p)`` with :func:`scipy.integrate.solve_ivp`. ``J`` is the caller's ``jac(t, y, p)`` or a
central finite difference of ``f``; ``df/dp`` is always a central finite difference. Because the
period itself moves with ``p``, ``dP/dp = s(T) + f(T, y(T), p) dT/dp``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .period_map import MapValue, PeriodMapError

__all__ = ["OdePeriodMap", "finite_difference_jacobian"]

Rhs = Callable[[float, np.ndarray, float], np.ndarray]


def finite_difference_jacobian(f: Rhs, t: float, y: np.ndarray, p: float,
                               rel_step: float = 1e-7) -> np.ndarray:
    """Central-difference ``df/dy`` at (t, y, p); step ``rel_step (1 + |y_j|)`` per column."""
    n = y.size
    J = np.empty((n, n))
    for j in range(n):
        h = rel_step * (1.0 + abs(y[j]))
        yp = y.copy()
        ym = y.copy()
        yp[j] += h
        ym[j] -= h
        J[:, j] = (np.asarray(f(t, yp, p)) - np.asarray(f(t, ym, p))) / (2.0 * h)
    return J


class OdePeriodMap:
    """``P(y, p)``: the flow of ``f`` from ``t0`` over one forcing period ``period(p)`` (s).

    rtol, atol: solve_ivp tolerances on the augmented system (state, monodromy, sensitivity).
    rel_step: relative finite-difference step for ``df/dp``, ``dT/dp`` and, without ``jac``,
    ``df/dy``.
    """

    def __init__(self, f: Rhs, period: Callable[[float], float], *,
                 jac: Callable[[float, np.ndarray, float], np.ndarray] | None = None,
                 t0: float = 0.0, method: str = "DOP853", rtol: float = 1e-10,
                 atol: float = 1e-12, rel_step: float = 1e-6):
        self.f = f
        self.period = period
        self.jac = jac
        self.t0 = float(t0)
        self.method = method
        self.rtol = rtol
        self.atol = atol
        self.rel_step = rel_step

    def _jacobian(self, t: float, y: np.ndarray, p: float) -> np.ndarray:
        if self.jac is not None:
            return np.asarray(self.jac(t, y, p), dtype=float)
        return finite_difference_jacobian(self.f, t, y, p, self.rel_step)

    def _dp_step(self, p: float) -> float:
        return self.rel_step * (1.0 + abs(p))

    def __call__(self, y: np.ndarray, p: float) -> MapValue:
        y = np.asarray(y, dtype=float)
        n = y.size
        h = self._dp_step(p)
        f = self.f

        def augmented(t, z):
            x = z[:n]
            Phi = z[n:n + n * n].reshape(n, n)
            s = z[n + n * n:]
            J = self._jacobian(t, x, p)
            fp = (np.asarray(f(t, x, p + h)) - np.asarray(f(t, x, p - h))) / (2.0 * h)
            return np.concatenate((f(t, x, p), (J @ Phi).ravel(), J @ s + fp))

        T = float(self.period(p))
        if not (np.isfinite(T) and T > 0.0):
            raise PeriodMapError(f"forcing period T({p}) = {T} s: needs a finite T > 0")
        z0 = np.concatenate((y, np.eye(n).ravel(), np.zeros(n)))
        sol = solve_ivp(augmented, (self.t0, self.t0 + T), z0, method=self.method,
                        rtol=self.rtol, atol=self.atol)
        if not sol.success:
            raise PeriodMapError(f"integration over one period at p = {p} failed: {sol.message}")
        z = sol.y[:, -1]
        end = z[:n]
        dT = (float(self.period(p + h)) - float(self.period(p - h))) / (2.0 * h)
        dp = z[n + n * n:] + np.asarray(f(self.t0 + T, end, p)) * dT
        return MapValue(end.copy(), z[n:n + n * n].reshape(n, n).copy(), dp)
