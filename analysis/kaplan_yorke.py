"""Kaplan-Yorke (Lyapunov) dimension of an attractor from its Lyapunov spectrum."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["kaplan_yorke_dimension"]


def kaplan_yorke_dimension(exponents: ArrayLike) -> float:
    """Kaplan-Yorke dimension D = k + S_k / |lambda_{k+1}| (dimensionless).

    The exponents (any unit of 1/time, or per iteration for maps; only their ratios matter) are
    sorted descending first, so the input order does not matter. ``S_j`` is the sum of the ``j``
    largest exponents and ``k`` the largest ``j`` with ``S_j >= 0``:

    - ``lambda_1 < 0`` (a stable fixed point): ``k = 0`` and D = 0;
    - the partial sums never turn negative (volume does not contract, e.g. an all-positive or
      conservative spectrum): ``k = n`` and D = n, the full dimension;
    - an exactly zero partial sum counts as non-negative, so ``[1, -1]`` gives 2 and
      ``[0, -1]`` gives 1.

    D is the zero crossing of the piecewise-linear interpolation of ``j -> S_j``; it is
    therefore continuous and non-decreasing in every exponent, and lies in ``[0, n]``.
    """
    lam = np.sort(np.asarray(exponents, dtype=float).ravel())[::-1]
    if lam.size == 0:
        raise ValueError("kaplan_yorke_dimension needs at least one exponent")
    if not np.all(np.isfinite(lam)):
        raise ValueError(f"exponents must be finite, got {lam}")
    partial = np.cumsum(lam)
    nonneg = np.flatnonzero(partial >= 0.0)
    if nonneg.size == 0:
        return 0.0
    # The sorted partial sums are concave in j, so the non-negative ones are a leading run and
    # the last of them is k (1-based index = position + 1).
    k = int(nonneg[-1]) + 1
    if k == lam.size:
        return float(lam.size)
    return k + float(partial[k - 1]) / abs(float(lam[k]))
