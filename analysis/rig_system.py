"""Allocation-light compiled right-hand side, events and Jacobian of the rig for long analyses.

The reference kernel (:mod:`pendulab.models.kernel`) is general (slack cable, LuGre states,
hybrid modes) and pays for it in every call: it allocates its work arrays, calls LAPACK through
``np.linalg.solve`` (nine times for the Jacobian) and evaluates the full ``accelerations`` (a
second linear solve) inside ``events`` just to watch the cable tension. Measured on the 2-core
dev machine: 1.55 us per ``rhs`` and 1.2 us per ``events`` call. An orbit diagram makes 10^9
such calls, so this module holds the same equations for the smooth, taut case with

* the generated ``eom_*`` / ``jac_*`` functions (the same physics, no second derivation),
* one in-place LU factorisation with partial pivoting of the 2-4 active rows (``_lu``), reused
  for the accelerations and all Jacobian columns,
* events that test only the l1 bounds and the Poincare hyperplane: with a bilateral cable the
  kernel's tension event only records a sign change, it never changes the motion.

It covers ``friction.model`` "none" and "coulomb_viscous", ``rig.cable = "bilateral"``, every
connection, every excitation and the solenoid (through the kernel's own ``excitation`` and
``solenoid``). :func:`supports` says whether a scenario is covered; everything else falls back to
the reference kernel. ``tests/test_rig_analysis.py`` checks ``rhs`` and ``jacobian`` against the
kernel's to round-off.

State layouts (SI units: m, rad, m/s, rad/s):

* ``rhs``: the 8-D state [l1, l2, phi1, phi2, l1', l2', phi1', phi2'];
* ``rhs_tangent``: the state, ``k`` tangent vectors (8 x k, row-major, ``Phi' = J Phi``) and one
  last component whose rate is ``tr J``: its increase over an interval is the exact integral of
  the phase-space contraction rate, so the sum of the exponents can be checked against it
  (Liouville) to integration accuracy, not to sampling accuracy.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pendulab.models import kernel as K
from pendulab.models import parameters as P

__all__ = ["rhs", "events", "jump", "jacobian", "rhs_tangent", "supports", "tangent_size"]


def supports(scenario) -> bool:
    """True if this module's equations equal the kernel's for ``scenario`` (taut, smooth)."""
    return (
        scenario.friction.model in ("none", "coulomb_viscous")
        and scenario.rig.cable == "bilateral"
    )


def tangent_size(k: int) -> int:
    """Length of the ``rhs_tangent`` state for ``k`` tangent vectors."""
    return 8 + 8 * k + 1


@njit(cache=True, error_model="numpy")
def _lu(A, n, piv):
    """In-place LU with partial pivoting of the leading n x n block; returns False if singular."""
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
def _lu_solve(A, n, piv, x):
    """Solve with the factors of ``_lu`` in place on x."""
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
def _active(conn, j):
    """Index in q = [l1, l2, phi1, phi2] of the j-th active coordinate of a connection."""
    if conn == 0:
        return j
    if conn == 1:
        return 0 if j == 0 else j + 1
    return 0 if j == 0 else 2


@njit(cache=True, error_model="numpy")
def _n_active(conn):
    return 4 if conn == 0 else (3 if conn == 1 else 2)


@njit(cache=True, error_model="numpy")
def rhs(t, y, p, mode, dydt):
    """dy/dt of the taut rig with smooth friction; same values as ``kernel.rhs`` in mode 0."""
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = K.excitation(t, p)
    Fem, _ = K.solenoid(t, p[P.LN] - p[P.S] - X0 - y[0], p)
    f1, f2, _, _ = K.friction_coefficients(y, X0d, p)
    A, b = K._eom(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M])
    n = _n_active(conn)
    piv = np.empty(4, dtype=np.int64)
    for i in range(8):
        dydt[i] = 0.0
    if not _lu(A, n, piv):
        for i in range(8):
            dydt[i] = np.nan
        return
    _lu_solve(A, n, piv, b)
    for j in range(n):
        q = _active(conn, j)
        dydt[q] = y[4 + q]
        dydt[4 + q] = b[j]
    for i in range(8, y.size):
        dydt[i] = 0.0


@njit(cache=True, error_model="numpy")
def events(t, y, p, mode, g):
    """The kernel's event list without the tension watch (inactive: 1.0) for a bilateral cable."""
    X0, _, _ = K.excitation(t, p)
    g[0] = y[0]
    g[1] = p[P.LN] - p[P.S] - X0 - y[0]
    g[2] = 1.0
    g[3] = K.section_value(y, p)
    # the kernel's stick-slip events (4, 5) never fire on this smooth path; every slot must be
    # written: the integrator compares all K.N_EVENTS values, and stale memory fired at random
    for i in range(4, g.size):
        g[i] = 1.0


@njit(cache=True, error_model="numpy")
def jump(t, y, p, mode, k):
    """l1 bounds end the run (kernel status codes); the section only records."""
    if k == K.EV_L1_LOWER:
        return -K.STATUS_L1_LOWER
    if k == K.EV_L1_UPPER:
        return -K.STATUS_L1_UPPER
    return mode


@njit(cache=True, error_model="numpy")
def jacobian(t, y, p, J):
    """d f / d y (8 x 8) of ``rhs``; the kernel's ``jacobian`` with one LU for all columns."""
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = K.excitation(t, p)
    Fem, dF_dyM = K.solenoid(t, p[P.LN] - p[P.S] - X0 - y[0], p)
    f1, f2, df1, df2 = K.friction_coefficients(y, X0d, p)
    A, b = K._eom(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M])
    dA_dy, db_dy, dA_df, db_df, db_dF = K._jac(conn, y, X0d, X0dd, Fem, f1, f2, p)
    n = _n_active(conn)
    piv = np.empty(4, dtype=np.int64)
    for i in range(8):
        for j in range(8):
            J[i, j] = 0.0
    if not _lu(A, n, piv):
        for i in range(8):
            for j in range(8):
                J[i, j] = np.nan
        return
    qdd = b.copy()
    _lu_solve(A, n, piv, qdd)
    for j in range(n):
        q = _active(conn, j)
        J[q, 4 + q] = 1.0
    col_rhs = np.empty(4)
    # d qdd / d x_m = A^-1 (db/dx_m - dA/dx_m qdd): the chain rule of A qdd = b.
    for m in range(2 * n):
        col = _active(conn, m) if m < n else 4 + _active(conn, m - n)
        for i in range(n):
            acc = db_dy[i, m]
            for j in range(n):
                acc -= dA_dy[i, j, m] * qdd[j]
            col_rhs[i] = acc
        if m == n:  # l1' column: the friction coefficients depend on the cable speeds
            for i in range(n):
                acc = db_df[i, 0] * df1 + db_df[i, 1] * df2
                for j in range(n):
                    acc -= (dA_df[i, j, 0] * df1 + dA_df[i, j, 1] * df2) * qdd[j]
                col_rhs[i] += acc
        if m == 0:  # l1 column: F_em depends on yM = Ln - s - X0 - l1
            for i in range(n):
                col_rhs[i] += db_dF[i] * (-dF_dyM)
        _lu_solve(A, n, piv, col_rhs)
        for i in range(n):
            J[4 + _active(conn, i), col] = col_rhs[i]


@njit(cache=True, error_model="numpy")
def rhs_tangent(t, Y, p, mode, dYdt):
    """State, k tangent vectors (Phi' = J Phi) and the running integral of tr J (see module)."""
    k = (Y.size - 9) // 8
    rhs(t, Y[:8], p, mode, dYdt[:8])
    J = np.empty((8, 8))
    jacobian(t, Y[:8], p, J)
    tr = 0.0
    for i in range(8):
        tr += J[i, i]
        for c in range(k):
            acc = 0.0
            for j in range(8):
                acc += J[i, j] * Y[8 + j * k + c]
            dYdt[8 + i * k + c] = acc
    dYdt[Y.size - 1] = tr
