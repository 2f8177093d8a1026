"""Small dense linear solves inside compiled kernels.

The reference right-hand side solves a 2x2 ... 4x4 system at every stage. numba's
``np.linalg.solve`` goes through LAPACK with an array copy and workspace allocation (about
0.8 us for 4x4, measured, more than the generated equations themselves); Gaussian
elimination with partial pivoting, written out for these sizes, costs a tenth of that.
``tests/test_linalg.py`` checks it against ``numpy.linalg.solve``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def solve_small(A, b):
    """x with A x = b for a small square A (partial pivoting); NaN where A is singular."""
    return solve_small_inplace(A.copy(), b.copy())


@njit(cache=True)
def solve_spd_inplace(M, x):
    """Solve for a symmetric positive definite M (the rig's mass matrix) by unpivoted
    elimination, about twice as fast as pivoting; falls back to pivoting on a non-positive
    pivot (which only an extreme friction term on M[0, 0] could cause). Overwrites M and x."""
    n = x.shape[0]
    for k in range(n):
        if not (M[k, k] > 0.0):
            return _pivoted_from(M, x, k)
        inv = 1.0 / M[k, k]
        for i in range(k + 1, n):
            fct = M[i, k] * inv
            for j in range(k + 1, n):
                M[i, j] -= fct * M[k, j]
            x[i] -= fct * x[k]
    for k in range(n - 1, -1, -1):
        acc = x[k]
        for j in range(k + 1, n):
            acc -= M[k, j] * x[j]
        x[k] = acc / M[k, k]
    return x


@njit(cache=True)
def _pivoted_from(M, x, k0):
    """Finish an elimination with partial pivoting from column k0 on (a valid state of
    unpivoted elimination is a valid start for it)."""
    return _eliminate(M, x, k0)


@njit(cache=True)
def solve_small_inplace(M, x):
    return _eliminate(M, x, 0)


@njit(cache=True)
def _eliminate(M, x, k0):
    """Gaussian elimination with partial pivoting from column k0; overwrites M, returns x."""
    n = x.shape[0]
    for k in range(k0, n):
        piv = k
        best = abs(M[k, k])
        for i in range(k + 1, n):
            v = abs(M[i, k])
            if v > best:
                best = v
                piv = i
        if best == 0.0 or not np.isfinite(best):
            x[:] = np.nan
            return x
        if piv != k:
            for j in range(k, n):
                tmp = M[k, j]
                M[k, j] = M[piv, j]
                M[piv, j] = tmp
            tmp = x[k]
            x[k] = x[piv]
            x[piv] = tmp
        inv = 1.0 / M[k, k]
        for i in range(k + 1, n):
            fct = M[i, k] * inv
            if fct != 0.0:
                for j in range(k + 1, n):
                    M[i, j] -= fct * M[k, j]
                x[i] -= fct * x[k]
    for k in range(n - 1, -1, -1):
        acc = x[k]
        for j in range(k + 1, n):
            acc -= M[k, j] * x[j]
        x[k] = acc / M[k, k]
    return x
