"""Detection and location of bifurcations between two consecutive orbits of a branch.

A test function (:mod:`.floquet`) whose sign differs at the two orbits brackets an event; the
root is found with :func:`scipy.optimize.brentq` along the branch: the secant between the two
orbits parameterised by ``sigma`` in [0, 1], each trial point corrected back onto the branch on
the hyperplane normal to the secant. Values within ``zero_tol`` of zero carry no sign, and a
Neimark-Sacker bracket counts only where the number of complex multipliers outside the unit
circle changes too (a conservative system's test is identically zero up to rounding).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .floquet import TEST_FUNCTIONS, complex_outside, crossing_pair, multipliers, test_values
from .period_map import MapValue, PeriodMap
from .shooting import NewtonResult, correct_on_branch

__all__ = ["Bifurcation", "locate_bifurcations"]

# |mu| of the located Neimark-Sacker pair must be this close to 1; otherwise the test vanished
# on a real pair with product 1 (a neutral saddle), which is no bifurcation.
NS_MODULUS_TOL = 1e-4


@dataclass(frozen=True)
class Bifurcation:
    """A located bifurcation of a branch of period-k orbits.

    kind: fold | period_doubling | neimark_sacker.
    p: the parameter (parameter units); y: the orbit's state at phase 0 there.
    multipliers: the Floquet multipliers there (complex, by decreasing modulus).
    located: whether the root finder converged (else ``p`` is the secant's linear estimate).
    index: the branch point just before the event.
    period: the period multiple k of the orbit.
    """

    kind: str
    p: float
    y: np.ndarray
    multipliers: np.ndarray
    located: bool
    index: int
    period: int = 1
    eigenvector: np.ndarray | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "param": self.p, "located": self.located,
                "period": self.period, "state": [float(v) for v in self.y],
                "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers]}


def _signs(values: np.ndarray, zero_tol: float) -> np.ndarray:
    return np.where(np.abs(values) > zero_tol, np.sign(values), 0.0)


def _eigenvector(monodromy: np.ndarray, target: complex) -> np.ndarray:
    w, V = np.linalg.eig(monodromy)
    return V[:, int(np.argmin(np.abs(w - target)))]


def locate_bifurcations(period_map: PeriodMap, X0: np.ndarray, X1: np.ndarray,
                        mu0: np.ndarray, mu1: np.ndarray, index: int, *, period: int = 1,
                        zero_tol: float = 1e-9, stability_tol: float = 1e-8,
                        location_tol: float = 1e-9, newton_tol: float = 1e-10,
                        chord: MapValue | None = None) -> list[Bifurcation]:
    """Every event between the branch points X0 and X1 (``(y, p)`` vectors with multipliers
    mu0, mu1), located along the branch; ``chord``: derivatives the corrections iterate with
    (see :func:`.shooting.correct_on_branch`)."""
    tau0, tau1 = test_values(mu0), test_values(mu1)
    s0, s1 = _signs(tau0, zero_tol), _signs(tau1, zero_tol)
    if complex_outside(mu0, stability_tol) == complex_outside(mu1, stability_tol):
        s1[2] = s0[2]
    secant = X1 - X0
    length = float(np.linalg.norm(secant))
    n = X0.size - 1
    cache: dict[float, NewtonResult] = {}

    def on_branch(sigma: float) -> NewtonResult:
        if sigma not in cache:
            cache[sigma] = correct_on_branch(period_map, X0 + sigma * secant, secant,
                                             tol=newton_tol, chord=chord)
        return cache[sigma]

    found: list[Bifurcation] = []
    for k, kind in enumerate(TEST_FUNCTIONS):
        if s0[k] == 0.0 or s1[k] == 0.0 or s0[k] == s1[k]:
            continue

        def g(sigma: float, k=k) -> float:
            if sigma == 0.0:
                return float(tau0[k])
            if sigma == 1.0:
                return float(tau1[k])
            res = on_branch(sigma)
            if not res.converged:
                raise _CorrectionFailed
            return float(test_values(multipliers(res.value.monodromy))[k])

        try:
            sigma = brentq(g, 0.0, 1.0, xtol=location_tol / max(length, 1e-300), rtol=1e-15)
            res = on_branch(sigma) if 0.0 < sigma < 1.0 else None
            located = res is None or res.converged
        except _CorrectionFailed:
            sigma, res, located = tau0[k] / (tau0[k] - tau1[k]), None, False
        X = X0 + sigma * secant
        if res is not None and res.converged:
            y, p, M = res.y, res.p, res.value.monodromy
        else:
            y, p = X[:n], float(X[n])
            M = None
        mu = multipliers(M) if M is not None else np.full(n, np.nan + 0j)
        eigvec = None
        if kind == "neimark_sacker" and M is not None:
            pair = crossing_pair(mu)
            if pair is None or abs(abs(pair[0]) - 1.0) > NS_MODULUS_TOL:
                continue
        if kind == "period_doubling" and M is not None:
            eigvec = np.real(_eigenvector(M, -1.0))
        found.append(Bifurcation(kind, p, np.asarray(y, dtype=float), mu, located, index,
                                 period, eigvec))
    return found


class _CorrectionFailed(Exception):
    """A trial point of the root finder could not be corrected onto the branch."""
