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


@njit(cache=True, error_model="numpy")
def solve_small(A, b):
    """x with A x = b for a small square A (partial pivoting); NaN where A is singular."""
    return solve_small_inplace(A.copy(), b.copy())


@njit(cache=True, error_model="numpy")
def solve_spd_inplace(M, x):
    """Solve for a symmetric positive definite M (the rig's mass matrix) by unpivoted
    elimination, about twice as fast as pivoting; falls back to pivoting on a non-positive
    pivot (which only an extreme friction term on M[0, 0] could cause). Overwrites M and x."""
    n = x.shape[0]
    for k in range(n):
        if not (M[k, k] > 0.0):
            # a valid state of unpivoted elimination is a valid start for pivoting
            return _eliminate(M, x, k)
        inv = 1.0 / M[k, k]
        for i in range(k + 1, n):
            fct = M[i, k] * inv
            for j in range(k + 1, n):
                M[i, j] -= fct * M[k, j]
            x[i] -= fct * x[k]
    return _back_substitute(M, x)


@njit(cache=True, error_model="numpy")
def solve_small_inplace(M, x):
    return _eliminate(M, x, 0)


@njit(cache=True, error_model="numpy")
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
    return _back_substitute(M, x)


@njit(cache=True, error_model="numpy")
def solve_sym4(a00, a01, a02, a03, a11, a12, a13, a22, a23, a33, b0, b1, b2, b3):
    """A x = b for a symmetric 4x4 A given by its upper triangle (LDL^T in scalars, no
    allocation; the pivoted array solver when a pivot is not positive)."""
    d0 = a00
    if not (d0 > 0.0):
        return _sym_array4(a00, a01, a02, a03, a11, a12, a13, a22, a23, a33, b0, b1, b2, b3)
    l10 = a01 / d0
    l20 = a02 / d0
    l30 = a03 / d0
    d1 = a11 - l10 * a01
    if not (d1 > 0.0):
        return _sym_array4(a00, a01, a02, a03, a11, a12, a13, a22, a23, a33, b0, b1, b2, b3)
    u12 = a12 - l10 * a02
    u13 = a13 - l10 * a03
    l21 = u12 / d1
    l31 = u13 / d1
    d2 = a22 - l20 * a02 - l21 * u12
    if not (d2 > 0.0):
        return _sym_array4(a00, a01, a02, a03, a11, a12, a13, a22, a23, a33, b0, b1, b2, b3)
    u23 = a23 - l20 * a03 - l21 * u13
    l32 = u23 / d2
    d3 = a33 - l30 * a03 - l31 * u13 - l32 * u23
    if not (d3 > 0.0):
        return _sym_array4(a00, a01, a02, a03, a11, a12, a13, a22, a23, a33, b0, b1, b2, b3)
    z0 = b0
    z1 = b1 - l10 * z0
    z2 = b2 - l20 * z0 - l21 * z1
    z3 = b3 - l30 * z0 - l31 * z1 - l32 * z2
    x3 = z3 / d3
    x2 = z2 / d2 - l32 * x3
    x1 = z1 / d1 - l21 * x2 - l31 * x3
    x0 = z0 / d0 - l10 * x1 - l20 * x2 - l30 * x3
    return x0, x1, x2, x3


@njit(cache=True, error_model="numpy")
def _sym_array4(a00, a01, a02, a03, a11, a12, a13, a22, a23, a33, b0, b1, b2, b3):
    A = np.array([[a00, a01, a02, a03], [a01, a11, a12, a13], [a02, a12, a22, a23],
                  [a03, a13, a23, a33]])
    x = solve_small_inplace(A, np.array([b0, b1, b2, b3]))
    return x[0], x[1], x[2], x[3]


@njit(cache=True, error_model="numpy")
def solve_sym3(a00, a01, a02, a11, a12, a22, b0, b1, b2):
    """:func:`solve_sym4` for 3x3 (returns three values)."""
    x0, x1, x2, _ = solve_sym4(a00, a01, a02, 0.0, a11, a12, 0.0, a22, 0.0, 1.0,
                               b0, b1, b2, 0.0)
    return x0, x1, x2


@njit(cache=True, error_model="numpy")
def solve_sym2(a00, a01, a11, b0, b1):
    """:func:`solve_sym4` for 2x2 (returns two values)."""
    x0, x1, _, _ = solve_sym4(a00, a01, 0.0, 0.0, a11, 0.0, 0.0, 1.0, 0.0, 1.0,
                              b0, b1, 0.0, 0.0)
    return x0, x1


@njit(cache=True, error_model="numpy")
def _back_substitute(M, x):
    """Solve the upper triangle of an eliminated M in place of x."""
    n = x.shape[0]
    for k in range(n - 1, -1, -1):
        acc = x[k]
        for j in range(k + 1, n):
            acc -= M[k, j] * x[j]
        x[k] = acc / M[k, k]
    return x


@njit(cache=True, error_model="numpy")
def lu_factor_inplace(A, n, piv):
    """LU with partial pivoting of the leading n x n block of A, in place (L below the
    diagonal, unit diagonal implied); row swaps into piv (n,). False where A is singular.
    Factor once, then :func:`lu_solve_inplace` for every right-hand side (the Jacobian needs
    nine: the accelerations and one per state column)."""
    for c in range(n):
        r = c
        big = abs(A[c, c])
        for i in range(c + 1, n):
            if abs(A[i, c]) > big:
                big = abs(A[i, c])
                r = i
        piv[c] = r
        if big == 0.0:
            return False
        if r != c:
            for j in range(n):
                tmp = A[c, j]
                A[c, j] = A[r, j]
                A[r, j] = tmp
        inv = 1.0 / A[c, c]
        for i in range(c + 1, n):
            A[i, c] *= inv
            f = A[i, c]
            if f != 0.0:
                for j in range(c + 1, n):
                    A[i, j] -= f * A[c, j]
    return True


@njit(cache=True, error_model="numpy")
def lu_solve_inplace(A, n, piv, x):
    """Solve A x = b with the factors of :func:`lu_factor_inplace`, in place of x (= b)."""
    for c in range(n):
        r = piv[c]
        if r != c:
            tmp = x[c]
            x[c] = x[r]
            x[r] = tmp
    for i in range(1, n):
        acc = x[i]
        for j in range(i):
            acc -= A[i, j] * x[j]
        x[i] = acc
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for j in range(i + 1, n):
            acc -= A[i, j] * x[j]
        x[i] = acc / A[i, i]


@njit(cache=True, error_model="numpy")
def _lu_pivot(c, r0, r1, r2, r3):
    """Rows (5-tuples: 4 coefficients and the right-hand side) with the partial pivot of
    column c moved to row c, as :func:`lu_factor_inplace` chooses it (the first largest
    |A[i, c]|, i >= c); then that |pivot| and its row before the swap."""
    rows = (r0, r1, r2, r3)
    r = c
    big = abs(rows[c][c])
    for i in range(c + 1, 4):
        if abs(rows[i][c]) > big:
            big = abs(rows[i][c])
            r = i
    if r == c:
        return r0, r1, r2, r3, big, r
    if c == 0:
        if r == 1:
            return r1, r0, r2, r3, big, r
        if r == 2:
            return r2, r1, r0, r3, big, r
        return r3, r1, r2, r0, big, r
    if c == 1:
        if r == 2:
            return r0, r2, r1, r3, big, r
        return r0, r3, r2, r1, big, r
    return r0, r1, r3, r2, big, r


@njit(cache=True, error_model="numpy")
def _lu_eliminate(c, pr, row):
    """``row`` after the elimination of column c by the pivot row ``pr``: the update of
    :func:`lu_factor_inplace` (skipped for a zero multiplier, as there) and the forward
    substitution of :func:`lu_solve_inplace` on the right-hand side (never skipped, as there).
    Entries left of c + 1 are no longer read."""
    f = row[c] * (1.0 / pr[c])
    a1, a2, a3 = row[1], row[2], row[3]
    if f != 0.0:
        if c < 1:
            a1 = a1 - f * pr[1]
        if c < 2:
            a2 = a2 - f * pr[2]
        a3 = a3 - f * pr[3]
    return (row[0], a1, a2, a3, row[4] - f * pr[4])


@njit(cache=True, error_model="numpy")
def lu_solve4(a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32, a33,
              b0, b1, b2, b3):
    """x with A x = b (4 x 4, any A) in scalars: the same floating-point operations in the
    same order as :func:`lu_factor_inplace` + :func:`lu_solve_inplace` (bit-identical
    results, ``tests/test_linalg.py``), without their arrays: no allocation per call.
    NaN where a pivot is zero."""
    r0 = (a00, a01, a02, a03, b0)
    r1 = (a10, a11, a12, a13, b1)
    r2 = (a20, a21, a22, a23, b2)
    r3 = (a30, a31, a32, a33, b3)
    # written out per column: constant column indices let the compiler keep all in registers
    r0, r1, r2, r3, big, _ = _lu_pivot(0, r0, r1, r2, r3)
    if big == 0.0:
        return np.nan, np.nan, np.nan, np.nan
    r1 = _lu_eliminate(0, r0, r1)
    r2 = _lu_eliminate(0, r0, r2)
    r3 = _lu_eliminate(0, r0, r3)
    r0, r1, r2, r3, big, _ = _lu_pivot(1, r0, r1, r2, r3)
    if big == 0.0:
        return np.nan, np.nan, np.nan, np.nan
    r2 = _lu_eliminate(1, r1, r2)
    r3 = _lu_eliminate(1, r1, r3)
    r0, r1, r2, r3, big, _ = _lu_pivot(2, r0, r1, r2, r3)
    if big == 0.0:
        return np.nan, np.nan, np.nan, np.nan
    r3 = _lu_eliminate(2, r2, r3)
    if abs(r3[3]) == 0.0:
        return np.nan, np.nan, np.nan, np.nan
    x3 = r3[4] / r3[3]
    x2 = (r2[4] - r2[3] * x3) / r2[2]
    x1 = ((r1[4] - r1[2] * x2) - r1[3] * x3) / r1[1]
    x0 = (((r0[4] - r0[1] * x1) - r0[2] * x2) - r0[3] * x3) / r0[0]
    return x0, x1, x2, x3


@njit(cache=True, error_model="numpy")
def _lu_store(c, pr, row):
    """:func:`_lu_eliminate` keeping the multiplier in column c (the L factor), as
    :func:`lu_factor_inplace` stores it; the fifth entry is left as it was."""
    f = row[c] * (1.0 / pr[c])
    a1, a2, a3 = row[1], row[2], row[3]
    if f != 0.0:
        if c < 1:
            a1 = a1 - f * pr[1]
        if c < 2:
            a2 = a2 - f * pr[2]
        a3 = a3 - f * pr[3]
    if c == 0:
        return (f, a1, a2, a3, row[4])
    if c == 1:
        return (row[0], f, a2, a3, row[4])
    return (row[0], row[1], f, a3, row[4])


@njit(cache=True, error_model="numpy")
def lu_factor4(a00, a01, a02, a03, a10, a11, a12, a13, a20, a21, a22, a23, a30, a31, a32,
               a33):
    """:func:`lu_factor_inplace` of a 4 x 4 matrix in scalars, bit for bit: (ok, rows, piv)
    with rows the four factored rows (L below the diagonal, U on and above it) and piv the
    row swaps; for :func:`lu_solve4_factored`, one factorisation and many right-hand sides."""
    r0 = (a00, a01, a02, a03, 0.0)
    r1 = (a10, a11, a12, a13, 0.0)
    r2 = (a20, a21, a22, a23, 0.0)
    r3 = (a30, a31, a32, a33, 0.0)
    r0, r1, r2, r3, big0, p0 = _lu_pivot(0, r0, r1, r2, r3)
    if big0 != 0.0:
        r1 = _lu_store(0, r0, r1)
        r2 = _lu_store(0, r0, r2)
        r3 = _lu_store(0, r0, r3)
    r0, r1, r2, r3, big1, p1 = _lu_pivot(1, r0, r1, r2, r3)
    if big1 != 0.0:
        r2 = _lu_store(1, r1, r2)
        r3 = _lu_store(1, r1, r3)
    r0, r1, r2, r3, big2, p2 = _lu_pivot(2, r0, r1, r2, r3)
    if big2 != 0.0:
        r3 = _lu_store(2, r2, r3)
    ok = big0 != 0.0 and big1 != 0.0 and big2 != 0.0 and abs(r3[3]) != 0.0
    return ok, (r0, r1, r2, r3), (p0, p1, p2)


@njit(cache=True, error_model="numpy")
def _swap_to(c, r, x0, x1, x2, x3):
    """x with entries c and r exchanged (r >= c)."""
    if r == c:
        return x0, x1, x2, x3
    if c == 0:
        if r == 1:
            return x1, x0, x2, x3
        if r == 2:
            return x2, x1, x0, x3
        return x3, x1, x2, x0
    if c == 1:
        if r == 2:
            return x0, x2, x1, x3
        return x0, x3, x2, x1
    return x0, x1, x3, x2


@njit(cache=True, error_model="numpy")
def lu_solve4_factored(rows, piv, b0, b1, b2, b3):
    """:func:`lu_solve_inplace` with the factors of :func:`lu_factor4`, in scalars, bit for
    bit (the swaps in order, then the forward and the backward substitution)."""
    r0, r1, r2, r3 = rows
    x0, x1, x2, x3 = _swap_to(0, piv[0], b0, b1, b2, b3)
    x0, x1, x2, x3 = _swap_to(1, piv[1], x0, x1, x2, x3)
    x0, x1, x2, x3 = _swap_to(2, piv[2], x0, x1, x2, x3)
    x1 = x1 - r1[0] * x0
    x2 = (x2 - r2[0] * x0) - r2[1] * x1
    x3 = ((x3 - r3[0] * x0) - r3[1] * x1) - r3[2] * x2
    x3 = x3 / r3[3]
    x2 = (x2 - r2[3] * x3) / r2[2]
    x1 = ((x1 - r1[2] * x2) - r1[3] * x3) / r1[1]
    x0 = (((x0 - r0[1] * x1) - r0[2] * x2) - r0[3] * x3) / r0[0]
    return x0, x1, x2, x3
