"""The one interface the continuation core needs: a period map ``P(y, p)`` with its monodromy.

A period map sends the state at phase 0 of the forcing to the state one forcing period later,
at parameter ``p``. It returns the image together with ``dP/dy`` (the monodromy matrix, whose
eigenvalues are the Floquet multipliers) and ``dP/dp``. Any backend is adapted by writing one
callable with this signature; :class:`IteratedMap` builds the period-k map from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["MapValue", "PeriodMap", "PeriodMapError", "IteratedMap"]


class PeriodMapError(RuntimeError):
    """A period map could not be evaluated (integration failed, state left the model's domain).

    The Newton solver turns it into the status ``"map_failed"``; it never reaches the caller of
    the continuation."""


@dataclass(frozen=True)
class MapValue:
    """One evaluation of a period map.

    state: ``P(y, p)``, shape (n,), in the state's units.
    monodromy: ``dP/dy``, shape (n, n), dimensionless in consistent units.
    parameter_derivative: ``dP/dp``, shape (n,), state units per parameter unit.
    """

    state: np.ndarray
    monodromy: np.ndarray
    parameter_derivative: np.ndarray

    def is_finite(self) -> bool:
        return bool(np.all(np.isfinite(self.state)) and np.all(np.isfinite(self.monodromy))
                    and np.all(np.isfinite(self.parameter_derivative)))


class PeriodMap(Protocol):
    """``P(y, p) -> MapValue``; raises :class:`PeriodMapError` when it cannot be evaluated."""

    def __call__(self, y: np.ndarray, p: float) -> MapValue: ...


class IteratedMap:
    """The period-k map ``P^k(y, p)`` of a one-period map, with the chain rule for both
    derivatives: ``d P^k/dy = M_{k-1} ... M_0`` and
    ``d P^k/dp = M_{k-1} d P^{k-1}/dp + dP/dp (y_{k-1})``."""

    def __init__(self, base: PeriodMap, k: int):
        if k < 1:
            raise ValueError(f"period multiple k = {k}: needs k >= 1")
        self.base = base
        self.k = int(k)

    def __call__(self, y: np.ndarray, p: float) -> MapValue:
        value = self.base(np.asarray(y, dtype=float), p)
        monodromy = value.monodromy
        dp = value.parameter_derivative
        for _ in range(self.k - 1):
            value = self.base(value.state, p)
            dp = value.monodromy @ dp + value.parameter_derivative
            monodromy = value.monodromy @ monodromy
        return MapValue(value.state, monodromy, dp)
