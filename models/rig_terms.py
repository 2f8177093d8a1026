"""Compiled terms every mode of the rig shares: the layer below the kernel and the friction laws.

The slider excitation X0(t), the solenoid force on M, the sliding speeds over the pulleys, M's
position on a taut cable and the assembled generated equations A q'' = b of each connection.
:mod:`pendulab.models.kernel` (the modes, events and jumps) and the compiled friction laws of
:mod:`pendulab.models.friction` both build on these, so neither imports the other's internals
and the kernel can import the laws.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pendulab.models import parameters as P
from pendulab.models.actuators.crank import servo_sine_slider
from pendulab.models.actuators.solenoid import current_fraction
from pendulab.models.generated.equations import (
    eom_cable,
    eom_none,
    eom_spring,
    eom_spring_scalars,
    pulley_tensions,
)


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def cable_speeds(y, X0d, p):
    """Cable speed over O1 and over O2 (m/s)."""
    return p[P.CS] * X0d + y[4], y[4]



@njit(cache=True, error_model="numpy")
def taut_equations(conn, y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2):
    """(A, b) of the active coordinates of A q'' = b, for the signed friction coefficients f1,
    f2, the mass M (kg; 0 for the slack cable) and the viscous pulley coefficients d1, d2
    (N s/m) given."""
    l1, l2, phi1, phi2 = y[0], y[1], y[2], y[3]
    l1d, l2d, p1d, p2d = y[4], y[5], y[6], y[7]
    m1, m2, l20, k, c, g = p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G]
    s, Ln, nd, cs = p[P.S], p[P.LN], p[P.ND], p[P.CS]
    if conn == 0:
        return eom_spring(l1, l2, phi1, phi2, l1d, l2d, p1d, p2d, X0d, X0dd, Fem, f1, f2,
                          M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
    if conn == 1:
        return eom_cable(l1, phi1, phi2, l1d, p1d, p2d, X0d, X0dd, Fem, f1, f2,
                         M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
    return eom_none(l1, phi1, l1d, p1d, X0d, X0dd, Fem, f1, f2,
                    M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)



# active coordinates of each connection (spring, cable, none), padded with -1
ACTIVE_TABLE = np.array([[0, 1, 2, 3], [0, 2, 3, -1], [0, 2, -1, -1]], dtype=np.int64)
N_ACTIVE = np.array([4, 3, 2], dtype=np.int64)


@njit(cache=True, error_model="numpy")
def active_indices(conn):
    """Indices (into q) of the connection's coordinates: a view of a constant table."""
    return ACTIVE_TABLE[conn, : N_ACTIVE[conn]]


@njit(cache=True, error_model="numpy")
def taut_yM(y, X0, p):
    """M's depth below O1 (m) while the cable is taut: what the cable leaves of Ln."""
    return p[P.LN] - p[P.S] - X0 - y[0]



@njit(cache=True, error_model="numpy")
def tension_jump(phi1, l1d, X0d, f1, f2, T0n, p):
    """T_R = T2 - T0 (N) across both pulleys for the signed friction coefficients f1, f2, the
    normal tension T0n (N), phi1 (rad), l1' and X0' (m/s): the two-pulley law."""
    P1, Q1, P2, Q2 = pulley_tensions(phi1, l1d, X0d, f1, f2, p[P.D1], p[P.D2], p[P.CS])
    return (P2 - 1.0) * T0n + Q2



@njit(cache=True, error_model="numpy")
def slack_link_scalars(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2):
    """The scalar equations (upper triangle of A, then b: 14 values) of the rig whose m1-m2
    rope is slack: the spring connection's system with k = c = 0, so m2 moves freely at the
    distance L2 = l20 + l2 (l2 < 0) from m1. M (kg; 0 for a slack main cable) and d1, d2
    (N s/m) as in :func:`taut_equations`."""
    m1, m2, l20, g = p[P.M1], p[P.M2], p[P.L20], p[P.G]
    s, Ln, nd, cs = p[P.S], p[P.LN], p[P.ND], p[P.CS]
    return eom_spring_scalars(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0d, X0dd, Fem,
                              f1, f2, M, m1, m2, l20, 0.0, 0.0, g, s, Ln, d1, d2, nd, cs)


@njit(cache=True, error_model="numpy")
def impulse_mass_matrix(conn, y, X0d, f1, f2, p, M):
    """The mass matrix (kg, kg m, kg m^2) of an impulsive event: the active coordinates of
    ``conn`` (0: the slack-link system of :func:`slack_link_scalars`), with the main cable's
    friction loop closed for the impulsive tension (nd = 1: M's own momentum balance gives
    the tension impulse at M, whatever the smooth law's normal tension) and no finite forces.
    M = 0 for a slack main cable (then f1, f2 do not enter)."""
    m1, m2, l20, g = p[P.M1], p[P.M2], p[P.L20], p[P.G]
    s, Ln, cs = p[P.S], p[P.LN], p[P.CS]
    if conn == 1:
        A, _ = eom_cable(y[0], y[2], y[3], y[4], y[6], y[7], X0d, 0.0, 0.0, f1, f2,
                         M, m1, m2, l20, 0.0, 0.0, g, s, Ln, 0.0, 0.0, 1.0, cs)
    elif conn == 2:
        A, _ = eom_none(y[0], y[2], y[4], y[6], X0d, 0.0, 0.0, f1, f2,
                        M, m1, m2, l20, 0.0, 0.0, g, s, Ln, 0.0, 0.0, 1.0, cs)
    else:
        A, _ = eom_spring(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0d, 0.0, 0.0, f1,
                          f2, M, m1, m2, l20, 0.0, 0.0, g, s, Ln, 0.0, 0.0, 1.0, cs)
    return A
