"""Floquet multipliers of an orbit of a period map, its stability and the bifurcation test
functions.

Test functions (each changes sign where the named event happens):

* fold: ``det(M - I) = prod (mu_i - 1)``, a real multiplier through +1;
* period doubling: ``det(M + I) = prod (mu_i + 1)``, a real multiplier through -1;
* Neimark-Sacker: ``prod_{i<j} (mu_i mu_j - 1)`` (the determinant of the bialternate product
  ``M (.) M - I``), zero where two multipliers have product 1: a complex pair on the unit circle
  or a real "neutral saddle" pair (the latter is rejected after location).
"""

from __future__ import annotations

import numpy as np

__all__ = ["TEST_FUNCTIONS", "multipliers", "is_stable", "test_values", "crossing_pair",
           "complex_outside"]

TEST_FUNCTIONS = ("fold", "period_doubling", "neimark_sacker")


def multipliers(monodromy: np.ndarray) -> np.ndarray:
    """Floquet multipliers (complex, shape (n,)), sorted by decreasing modulus."""
    mu = np.linalg.eigvals(np.asarray(monodromy, dtype=float))
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def is_stable(mu: np.ndarray, tol: float = 1e-8) -> bool:
    """Linearly stable (or neutral within ``tol``): every ``|mu| <= 1 + tol``."""
    return bool(np.max(np.abs(mu)) <= 1.0 + tol)


def test_values(mu: np.ndarray) -> np.ndarray:
    """(fold, period_doubling, neimark_sacker) test values of the multipliers ``mu``."""
    fold = np.prod(mu - 1.0).real
    pd = np.prod(mu + 1.0).real
    i, j = np.triu_indices(mu.size, k=1)
    ns = np.prod(mu[i] * mu[j] - 1.0).real
    return np.array([fold, pd, ns])


def crossing_pair(mu: np.ndarray, imag_tol: float = 1e-8) -> np.ndarray | None:
    """The complex-conjugate pair whose modulus is nearest 1, or None if ``mu`` has no complex
    pair (the Neimark-Sacker test then vanished on a real neutral saddle)."""
    complex_mu = mu[np.abs(mu.imag) > imag_tol * np.maximum(1.0, np.abs(mu))]
    if complex_mu.size < 2:
        return None
    upper = complex_mu[complex_mu.imag > 0]
    if upper.size == 0:
        return None
    best = upper[np.argmin(np.abs(np.abs(upper) - 1.0))]
    return np.array([best, np.conj(best)])


def complex_outside(mu: np.ndarray, tol: float = 1e-8, imag_tol: float = 1e-8) -> int:
    """How many complex multipliers lie outside the unit circle by more than ``tol``: a
    Neimark-Sacker bifurcation changes this count (the test function alone also vanishes on
    neutral saddles, and on a conservative system's whole neutral range up to rounding)."""
    is_complex = np.abs(mu.imag) > imag_tol * np.maximum(1.0, np.abs(mu))
    return int(np.count_nonzero(is_complex & (np.abs(mu) > 1.0 + tol)))
