"""The rig's equations as compiled kernels: right-hand side, events, jumps, Jacobian.

State y (length ``p[N_STATE]``): [l1, l2, phi1, phi2, l1', l2', phi1', phi2'] (m, rad, m/s,
rad/s), then [yM, yM'] when the cable is unilateral (used only while slack), then the LuGre
bristle states [z1, z2] (m). Unused coordinates of the reduced connections ("cable": l2 = 0,
"none": l2 = phi2 = 0) stay at zero with zero rate.

Modes (bit flags): ``SLACK`` (unilateral cable, no tension: M falls on its own; the generated
equations with M = 0 and no cable force describe m1 and m2). Events: 0 l1 at its lower bound,
1 l1 at its upper bound Ln - s - X0 (or M at its pulley while slack), 2 the cable goes slack
(T0 falls through 0) / re-tensions (its path length reaches Ln), 3 an optional Poincare
hyperplane. Jumps: the bounds end the run; re-tensioning is an inelastic jerk along the cable.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pendulab.models import parameters as P
from pendulab.models.actuators.crank import servo_sine_slider
from pendulab.models.actuators.solenoid import current_fraction
from pendulab.models.generated.equations import (
    energy_cable,
    energy_none,
    energy_spring,
    eom_cable,
    eom_none,
    eom_spring,
    jac_cable,
    jac_none,
    jac_spring,
    pulley_tensions,
)

SLACK = 1
N_EVENTS = 4
EV_L1_LOWER, EV_L1_UPPER, EV_CABLE, EV_SECTION = range(4)
DIRECTIONS = np.array([-1, -1, -1, 0], dtype=np.int64)
# status codes returned through jump (as negative numbers)
STATUS_L1_LOWER = 1
STATUS_L1_UPPER = 2

# coordinates of each connection inside the 4-vector q
ACTIVE = ((0, 1, 2, 3), (0, 2, 3), (0, 2))


@njit(cache=True)
def excitation(t, p):
    """(X0, X0', X0'') in m, m/s, m/s^2."""
    kind = int(p[P.EXC_KIND])
    if kind == 1:
        f0 = p[P.EXC_PRM]
        w = p[P.EXC_PRM + 1]
        ph = w * t + p[P.EXC_PRM + 2]
        return f0 * math.sin(ph), f0 * w * math.cos(ph), -f0 * w * w * math.sin(ph)
    if kind == 2:
        return servo_sine_slider(t, p[P.EXC_PRM:P.EXC_PRM + P.N_EXC_PRM])
    return 0.0, 0.0, 0.0


@njit(cache=True)
def solenoid(t, yM, p):
    """Solenoid force on M (N, positive upward) and its derivative d F / d yM (N/m)."""
    if p[P.COILS_ON] == 0.0:
        return 0.0, 0.0
    x = yM - p[P.COIL_CENTER]
    x0 = p[P.TABLE_X0]
    dx = p[P.TABLE_DX]
    n = int(p[P.TABLE_N])
    u = (x - x0) / dx
    if u < 0.0 or u >= n:
        return 0.0, 0.0
    i = int(u)
    h = x - (x0 + i * dx)
    base = P.TABLE + 4 * i
    c0, c1, c2, c3 = p[base], p[base + 1], p[base + 2], p[base + 3]
    F = ((c0 * h + c1) * h + c2) * h + c3
    dF = (3.0 * c0 * h + 2.0 * c1) * h + c2
    frac = 1.0
    if p[P.SWITCHING] == 1.0:
        frac = current_fraction(t, p[P.SW_PERIOD], p[P.SW_DUTY], p[P.SW_TAU])
    return frac * F, frac * dF


@njit(cache=True)
def cable_speeds(y, X0d, p):
    """Cable speed over O1 and over O2 (m/s)."""
    return p[P.CS] * X0d + y[4], y[4]


@njit(cache=True)
def lugre_g(v, mu, p):
    """Stribeck curve of the LuGre model (dimensionless friction coefficient)."""
    mus = mu * p[P.LUGRE_STATIC]
    vs = p[P.LUGRE_VS]
    return mu + (mus - mu) * math.exp(-(v / vs) ** 2)


@njit(cache=True)
def lugre_zdot(z, v, mu, p):
    g = lugre_g(v, mu, p)
    if g <= 0.0:
        return v
    return v - p[P.LUGRE_SIGMA0] * abs(v) * z / g


@njit(cache=True)
def friction_coefficients(y, X0d, p):
    """Signed friction coefficients f1, f2 and df_i / dv_i (s/m) of the smooth laws."""
    model = int(p[P.FRICTION])
    v1, v2 = cable_speeds(y, X0d, p)
    if model == 1 or model == 2:
        eps = p[P.EPS]
        t1 = math.tanh(v1 / eps)
        t2 = math.tanh(v2 / eps)
        mu1, mu2 = p[P.MU1], p[P.MU2]
        return mu1 * t1, mu2 * t2, mu1 * (1.0 - t1 * t1) / eps, mu2 * (1.0 - t2 * t2) / eps
    if model == 3:
        iz = int(p[P.IDX_Z])
        z1, z2 = y[iz], y[iz + 1]
        s0, s1 = p[P.LUGRE_SIGMA0], p[P.LUGRE_SIGMA1]
        f1 = s0 * z1 + s1 * lugre_zdot(z1, v1, p[P.MU1], p)
        f2 = s0 * z2 + s1 * lugre_zdot(z2, v2, p[P.MU2], p)
        return f1, f2, 0.0, 0.0
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True)
def _eom(conn, y, X0d, X0dd, Fem, f1, f2, p, M):
    """(A, b) of the active coordinates; M = 0 gives the slack cable (no pulley forces)."""
    l1, l2, phi1, phi2 = y[0], y[1], y[2], y[3]
    l1d, l2d, p1d, p2d = y[4], y[5], y[6], y[7]
    m1, m2, l20, k, c, g = p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G]
    s, Ln, d1, d2, nd, cs = p[P.S], p[P.LN], p[P.D1], p[P.D2], p[P.ND], p[P.CS]
    if M == 0.0:
        d1 = 0.0
        d2 = 0.0
    if conn == 0:
        return eom_spring(l1, l2, phi1, phi2, l1d, l2d, p1d, p2d, X0d, X0dd, Fem, f1, f2,
                          M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
    if conn == 1:
        return eom_cable(l1, phi1, phi2, l1d, p1d, p2d, X0d, X0dd, Fem, f1, f2,
                         M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
    return eom_none(l1, phi1, l1d, p1d, X0d, X0dd, Fem, f1, f2,
                    M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)


@njit(cache=True)
def _jac(conn, y, X0d, X0dd, Fem, f1, f2, p):
    l1, l2, phi1, phi2 = y[0], y[1], y[2], y[3]
    l1d, l2d, p1d, p2d = y[4], y[5], y[6], y[7]
    M, m1, m2, l20, k, c, g = p[P.M], p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G]
    s, Ln, d1, d2, nd, cs = p[P.S], p[P.LN], p[P.D1], p[P.D2], p[P.ND], p[P.CS]
    if conn == 0:
        return jac_spring(l1, l2, phi1, phi2, l1d, l2d, p1d, p2d, X0d, X0dd, Fem, f1, f2,
                          M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
    if conn == 1:
        return jac_cable(l1, phi1, phi2, l1d, p1d, p2d, X0d, X0dd, Fem, f1, f2,
                         M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
    return jac_none(l1, phi1, l1d, p1d, X0d, X0dd, Fem, f1, f2,
                    M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)


@njit(cache=True)
def active_indices(conn):
    if conn == 0:
        return np.array([0, 1, 2, 3])
    if conn == 1:
        return np.array([0, 2, 3])
    return np.array([0, 2])


@njit(cache=True)
def taut_yM(y, X0, p):
    return p[P.LN] - p[P.S] - X0 - y[0]


@njit(cache=True)
def accelerations(t, y, p, mode):
    """q'' (4,), cable tension at M T0 (N), friction jump T_R (N), F_em (N), f1, f2.

    In SLACK mode the cable carries nothing: T0 = T_R = 0 and m1, m2 move as if M = 0.
    """
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    qdd = np.zeros(4)
    idx = active_indices(conn)
    if mode & SLACK:
        yM = y[int(p[P.IDX_YM])]
        Fem, _ = solenoid(t, yM, p)
        A, b = _eom(conn, y, X0d, X0dd, 0.0, 0.0, 0.0, p, 0.0)
        sol = np.linalg.solve(A, b)
        for j in range(idx.size):
            qdd[idx[j]] = sol[j]
        return qdd, 0.0, 0.0, Fem, 0.0, 0.0
    Fem, _ = solenoid(t, taut_yM(y, X0, p), p)
    f1, f2, _, _ = friction_coefficients(y, X0d, p)
    A, b = _eom(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M])
    sol = np.linalg.solve(A, b)
    for j in range(idx.size):
        qdd[idx[j]] = sol[j]
    M, g = p[P.M], p[P.G]
    T0 = M * (g + X0dd + qdd[0]) - Fem
    T0n = T0 if p[P.ND] == 1.0 else M * g - Fem
    P1, Q1, P2, Q2 = pulley_tensions(y[2], y[4], X0d, f1, f2, p[P.D1], p[P.D2], p[P.CS])
    T_R = (P2 - 1.0) * T0n + Q2
    return qdd, T0, T_R, Fem, f1, f2


@njit(cache=True)
def rhs(t, y, p, mode, dydt):
    qdd, T0, T_R, Fem, f1, f2 = accelerations(t, y, p, mode)
    for i in range(4):
        dydt[i] = y[4 + i]
        dydt[4 + i] = qdd[i]
    n = y.size
    for i in range(8, n):
        dydt[i] = 0.0
    if mode & SLACK:
        iy = int(p[P.IDX_YM])
        dydt[iy] = y[iy + 1]
        dydt[iy + 1] = p[P.G] - Fem / p[P.M]
    if p[P.FRICTION] == 3.0:
        X0, X0d, X0dd = excitation(t, p)
        iz = int(p[P.IDX_Z])
        v1, v2 = cable_speeds(y, X0d, p)
        if mode & SLACK:
            v1 = 0.0
            v2 = 0.0
        dydt[iz] = lugre_zdot(y[iz], v1, p[P.MU1], p)
        dydt[iz + 1] = lugre_zdot(y[iz + 1], v2, p[P.MU2], p)


@njit(cache=True)
def events(t, y, p, mode, g):
    X0, X0d, X0dd = excitation(t, p)
    g[0] = y[0]
    if mode & SLACK:
        yM = y[int(p[P.IDX_YM])]
        g[1] = yM  # M reaches its pulley
        # slack path length deficit: becomes zero (decreasing) when the cable re-tensions
        g[2] = p[P.LN] - (yM + p[P.S] + X0 + y[0])
    else:
        g[1] = p[P.LN] - p[P.S] - X0 - y[0]
        qdd, T0, T_R, Fem, f1, f2 = accelerations(t, y, p, mode)
        g[2] = T0
    if p[P.SECTION_ON] == 1.0:
        acc = -p[P.SECTION_OFFSET]
        for i in range(8):
            acc += p[P.SECTION_NORMAL + i] * y[i]
        g[3] = acc
    else:
        g[3] = 1.0


@njit(cache=True)
def retension(t, y, p):
    """Inelastic jerk that makes the cable inextensible again: y changed in place.

    Generalized velocities (q', yM') jump by -A^-1 G^T lam so that the cable's rate
    G (q', yM') + X0' = 0 afterwards; A is block-diag(A_slack(q), M), G = [1, 0, 0, 0, 1].
    """
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    A, b = _eom(conn, y, X0d, X0dd, 0.0, 0.0, 0.0, p, 0.0)
    idx = active_indices(conn)
    n = idx.size
    e0 = np.zeros(n)
    e0[0] = 1.0
    w = np.linalg.solve(A, e0)  # A^-1 G_q^T (l1 is the first active coordinate)
    iy = int(p[P.IDX_YM])
    M = p[P.M]
    rate = y[4] + y[iy + 1] + X0d
    lam = rate / (w[0] + 1.0 / M)
    for j in range(n):
        y[4 + idx[j]] -= w[j] * lam
    y[iy + 1] -= lam / M


@njit(cache=True)
def jump(t, y, p, mode, k):
    if k == EV_L1_LOWER:
        return -STATUS_L1_LOWER
    if k == EV_L1_UPPER:
        return -STATUS_L1_UPPER
    if k == EV_CABLE:
        if p[P.CABLE_UNILATERAL] == 0.0:
            return mode  # bilateral: a negative tension is only recorded
        X0, X0d, X0dd = excitation(t, p)
        iy = int(p[P.IDX_YM])
        if mode & SLACK:
            retension(t, y, p)
            y[iy] = 0.0
            y[iy + 1] = 0.0
            return mode & ~SLACK
        y[iy] = taut_yM(y, X0, p)
        y[iy + 1] = -X0d - y[4]
        return mode | SLACK
    return mode


@njit(cache=True)
def jacobian(t, y, p, J):
    """d f / d y (8x8, taut mode, smooth friction) from the generated derivatives."""
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    yM = taut_yM(y, X0, p)
    Fem, dF_dyM = solenoid(t, yM, p)
    f1, f2, df1, df2 = friction_coefficients(y, X0d, p)
    A, b = _eom(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M])
    qdd_r = np.linalg.solve(A, b)
    dA_dy, db_dy, dA_df, db_df, db_dF = _jac(conn, y, X0d, X0dd, Fem, f1, f2, p)
    idx = active_indices(conn)
    n = idx.size
    for i in range(8):
        for j in range(8):
            J[i, j] = 0.0
    for j in range(n):
        J[idx[j], 4 + idx[j]] = 1.0
    # reduced state index m -> full column: m < n: coordinate idx[m]; else rate 4 + idx[m-n]
    rhs_m = np.zeros(n)
    for m in range(2 * n):
        col = idx[m] if m < n else 4 + idx[m - n]
        for i in range(n):
            acc = db_dy[i, m]
            for j in range(n):
                acc -= dA_dy[i, j, m] * qdd_r[j]
            rhs_m[i] = acc
        if m == n:  # l1' column: friction coefficients depend on the cable speeds
            for i in range(n):
                acc = db_df[i, 0] * df1 + db_df[i, 1] * df2
                for j in range(n):
                    acc -= (dA_df[i, j, 0] * df1 + dA_df[i, j, 1] * df2) * qdd_r[j]
                rhs_m[i] += acc
        if m == 0:  # l1 column: F_em depends on yM = Ln - s - X0 - l1
            for i in range(n):
                rhs_m[i] += db_dF[i] * (-dF_dyM)
        sol = np.linalg.solve(A, rhs_m)
        for i in range(n):
            J[4 + idx[i], col] = sol[i]


@njit(cache=True)
def rhs_variational(t, Y, p, mode, dYdt):
    """State (8) plus k tangent vectors (8 x k, row-major after the state): Phi' = J Phi."""
    y = Y[:8]
    d = np.zeros(8)
    rhs(t, y, p, mode, d)
    dYdt[:8] = d
    J = np.zeros((8, 8))
    jacobian(t, y, p, J)
    k = (Y.size - 8) // 8
    Phi = Y[8:].reshape(8, k)
    dPhi = J @ Phi
    dYdt[8:] = dPhi.ravel()


@njit(cache=True)
def no_events(t, y, p, mode, g):
    g[0] = 1.0


@njit(cache=True)
def no_jump(t, y, p, mode, k):
    return mode


@njit(cache=True)
def energy(t, y, p, mode):
    """Mechanical energy T + U (J) of the rig (M's own terms from yM while slack)."""
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    l1, l2, phi1, phi2 = y[0], y[1], y[2], y[3]
    l1d, l2d, p1d, p2d = y[4], y[5], y[6], y[7]
    m1, m2, l20, k, c, g = p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G]
    s, Ln, d1, d2, nd, cs = p[P.S], p[P.LN], p[P.D1], p[P.D2], p[P.ND], p[P.CS]
    M = 0.0 if mode & SLACK else p[P.M]
    if conn == 0:
        E = energy_spring(l1, l2, phi1, phi2, l1d, l2d, p1d, p2d, X0, X0d,
                          M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
    elif conn == 1:
        E = energy_cable(l1, phi1, phi2, l1d, p1d, p2d, X0, X0d,
                         M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
    else:
        E = energy_none(l1, phi1, l1d, p1d, X0, X0d,
                        M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
    if mode & SLACK:
        iy = int(p[P.IDX_YM])
        E += 0.5 * p[P.M] * y[iy + 1] ** 2 - p[P.M] * g * y[iy]
    return E


@njit(cache=True)
def diagnostics(ts, ys, modes, p, out):
    """Per output sample: [X0, X0', X0'', T0, T_R, F_em, energy, l1'', l2'', phi1'', phi2'',
    yM, yM', power_friction, power_damping, power_em] into out[n, 16]."""
    for i in range(ts.size):
        t = ts[i]
        y = ys[i]
        mode = modes[i]
        X0, X0d, X0dd = excitation(t, p)
        qdd, T0, T_R, Fem, f1, f2 = accelerations(t, y, p, mode)
        out[i, 0], out[i, 1], out[i, 2] = X0, X0d, X0dd
        out[i, 3], out[i, 4], out[i, 5] = T0, T_R, Fem
        out[i, 6] = energy(t, y, p, mode)
        for j in range(4):
            out[i, 7 + j] = qdd[j]
        if mode & SLACK:
            iy = int(p[P.IDX_YM])
            out[i, 11], out[i, 12] = y[iy], y[iy + 1]
        else:
            out[i, 11] = taut_yM(y, X0, p)
            out[i, 12] = -X0d - y[4]
        # dissipated power (W) of the pulleys: (T1 - T0) v1 + (T2 - T1) v2
        v1, v2 = cable_speeds(y, X0d, p)
        T0n = T0 if p[P.ND] == 1.0 else p[P.M] * p[P.G] - Fem
        P1, Q1, P2, Q2 = pulley_tensions(y[2], y[4], X0d, f1, f2, p[P.D1], p[P.D2], p[P.CS])
        T1 = P1 * T0n + Q1 - T0n + T0
        T2 = T0 + T_R
        out[i, 13] = 0.0 if mode & SLACK else (T1 - T0) * v1 + (T2 - T1) * v2
        out[i, 14] = p[P.C] * y[5] ** 2 if p[P.CONNECTION] == 0.0 else 0.0
        out[i, 15] = Fem * -out[i, 12]  # solenoid power: upward force times upward speed
