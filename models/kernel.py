"""The rig's equations as compiled kernels: right-hand side, events, jumps, Jacobian.

State y (length ``p[N_STATE]``): [l1, l2, phi1, phi2, l1', l2', phi1', phi2'] (m, rad, m/s,
rad/s), then [yM, yM'] when the cable is unilateral (used only while slack), then the LuGre
bristle states [z1, z2] (m). Unused coordinates of the reduced connections ("cable": l2 = 0,
"none": l2 = phi2 = 0) stay at zero with zero rate.

Modes (bit flags): ``SLACK`` (unilateral cable, no tension: M falls on its own; the generated
equations with M = 0 and no cable force describe m1 and m2). The exact stick-slip friction
(friction code 2) adds ``STICK1`` / ``STICK2`` (the bearing of O1 / O2 sticks: v1 = 0, i.e. M at
rest, / v2 = l1' = 0) and ``NEG1`` / ``NEG2`` (slip direction at O1 / O2 negative: f_i = -mu_i;
clear: +mu_i). When both pulleys see the same speed (``p[SS_LINKED]``) they stick together
(``STICK1 | STICK2``) and slip together. Events: 0 l1 at its lower bound,
1 l1 at its upper bound Ln - s - X0 (or M at its pulley while slack), 2 the cable goes slack
(T0 falls through 0) / re-tensions (its path length reaches Ln), 3 an optional Poincare
hyperplane, 4 / 5 the stick-slip switch of O1 / O2 (slipping: s_i v_i falls through 0; sticking:
the static capacity margin falls through 0; linked pulleys use event 5 only). Jumps: the bounds
end the run; re-tensioning is an inelastic jerk along the cable; a stick-slip switch picks the
next mode (:func:`ss_decide`) and sets the stuck speed exactly to zero.

The analysis path (``p[ANALYSIS_PATH] = 1``, set by :mod:`pendulab.integrator.rig` for the
analyses of a smooth-friction, bilateral-cable rig): :func:`rhs` solves by one pivoted LU
(:func:`rhs_analysis` says why there are two arithmetics) and :func:`events` has no tension
event. The hot path of
:func:`rhs` (taut, smooth friction) computes the accelerations only, not the tensions;
:func:`jacobian` factors the mass matrix once for the accelerations and all eight columns;
:func:`rhs_tangent` adds k tangent vectors and the tr J integral (Lyapunov spectra).
``benchmarks/kernel_cost.py`` measures the cost of each.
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
    eom_cable_scalars,
    eom_none,
    eom_none_scalars,
    eom_spring,
    eom_spring_scalars,
    jac_cable,
    jac_none,
    jac_spring,
    pulley_tensions,
)
from pendulab.models.linalg import (
    lu_factor_inplace,
    lu_solve_inplace,
    solve_small,
    solve_spd_inplace,
    solve_sym2,
    solve_sym3,
    solve_sym4,
)

SLACK = 1
STICK1 = 2  # stick-slip: bearing of O1 sticks (v1 = cs X0' + l1' = 0: M at rest)
STICK2 = 4  # stick-slip: bearing of O2 sticks (v2 = l1' = 0: l1 exactly constant)
NEG1 = 8  # stick-slip: O1 slips with v1 < 0 (f1 = -mu1)
NEG2 = 16  # stick-slip: O2 slips with v2 < 0 (f2 = -mu2)
STICK = STICK1 | STICK2
N_EVENTS = 6
EV_L1_LOWER, EV_L1_UPPER, EV_CABLE, EV_SECTION, EV_PULLEY1, EV_PULLEY2 = range(6)
DIRECTIONS = np.array([-1, -1, -1, 0, -1, -1], dtype=np.int64)
# status codes returned through jump (as negative numbers)
STATUS_L1_LOWER = 1
STATUS_L1_UPPER = 2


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
def lugre_g(v, mu, p):
    """Stribeck curve of the LuGre model (dimensionless friction coefficient)."""
    mus = mu * p[P.LUGRE_STATIC]
    vs = p[P.LUGRE_VS]
    return mu + (mus - mu) * math.exp(-(v / vs) ** 2)


@njit(cache=True, error_model="numpy")
def lugre_zdot(z, v, mu, p):
    g = lugre_g(v, mu, p)
    if g <= 0.0:
        return v
    return v - p[P.LUGRE_SIGMA0] * abs(v) * z / g


@njit(cache=True, error_model="numpy")
def lugre_sigma1(v, p):
    """Bristle damping (s/m), faded out above the Stribeck speed: sigma1 exp(-(v / v_s)^2).

    A constant sigma1 adds sigma1 z' ~ sigma1 v to f while the bristle loads after a start or
    a reversal at speed v: with sigma1 ~ 10 s/m and v ~ 1 m/s that is f ~ 10, kappa far beyond
    the pulley law's pole at 2 (Canudas de Wit et al. 1995 and Olsson propose this fading for
    the same reason: the damping belongs to the presliding regime only).
    """
    vs = p[P.LUGRE_VS]
    return p[P.LUGRE_SIGMA1] * math.exp(-(v / vs) ** 2)


@njit(cache=True, error_model="numpy")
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
        s0 = p[P.LUGRE_SIGMA0]
        f1 = s0 * z1 + lugre_sigma1(v1, p) * lugre_zdot(z1, v1, p[P.MU1], p)
        f2 = s0 * z2 + lugre_sigma1(v2, p) * lugre_zdot(z2, v2, p[P.MU2], p)
        return f1, f2, 0.0, 0.0
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def _eom(conn, y, X0d, X0dd, Fem, f1, f2, p, M):
    """(A, b) of the active coordinates; M = 0 gives the slack cable (no pulley forces)."""
    if M == 0.0:
        return _eom_d(conn, y, X0d, X0dd, Fem, f1, f2, p, M, 0.0, 0.0)
    return _eom_d(conn, y, X0d, X0dd, Fem, f1, f2, p, M, p[P.D1], p[P.D2])


@njit(cache=True, error_model="numpy")
def _eom_d(conn, y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2):
    """(A, b) as :func:`_eom`, with the viscous pulley coefficients d1, d2 (N s/m) given."""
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


@njit(cache=True, error_model="numpy")
def _qdd_fast(conn, y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd):
    """q'' into qdd (4,) from the scalar generated equations and a scalar symmetric solve:
    the allocation-free hot path of the right-hand side (same numbers as _eom + solve)."""
    l1, l2, phi1, phi2 = y[0], y[1], y[2], y[3]
    l1d, l2d, p1d, p2d = y[4], y[5], y[6], y[7]
    m1, m2, l20, k, c, g = p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G]
    s, Ln, nd, cs = p[P.S], p[P.LN], p[P.ND], p[P.CS]
    if not regular(y, p):
        qdd[:] = np.nan
        return
    if conn == 0:
        e = eom_spring_scalars(l1, l2, phi1, phi2, l1d, l2d, p1d, p2d, X0d, X0dd, Fem, f1, f2,
                               M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
        x0, x1, x2, x3 = solve_sym4(e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7], e[8],
                                    e[9], e[10], e[11], e[12], e[13])
        qdd[0], qdd[1], qdd[2], qdd[3] = x0, x1, x2, x3
    elif conn == 1:
        e = eom_cable_scalars(l1, phi1, phi2, l1d, p1d, p2d, X0d, X0dd, Fem, f1, f2,
                              M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
        x0, x2, x3 = solve_sym3(e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7], e[8])
        qdd[0], qdd[1], qdd[2], qdd[3] = x0, 0.0, x2, x3
    else:
        e = eom_none_scalars(l1, phi1, l1d, p1d, X0d, X0dd, Fem, f1, f2,
                             M, m1, m2, l20, k, c, g, s, Ln, d1, d2, nd, cs)
        x0, x2 = solve_sym2(e[0], e[1], e[2], e[3], e[4])
        qdd[0], qdd[1], qdd[2], qdd[3] = x0, 0.0, x2, 0.0


@njit(cache=True, error_model="numpy")
def rhs_analysis(t, y, p, mode, dydt):
    """:func:`rhs` on the analysis path: taut cable, smooth friction, one pivoted LU.

    One set of equations, two arithmetics: the scalar LDL^T of the symmetric mass matrix
    (``linalg.solve_sym4``, the reference trajectories, the faster one) and, where
    ``p[ANALYSIS_PATH] = 1`` (set by ``pendulab.integrator.rig`` for the analyses of a
    smooth-friction, bilateral-cable rig), this pivoted LU of the array form (orbit diagrams,
    sections, Lyapunov spectra). They agree to round-off, but the Fig. 9 orbits amplify one ulp
    of the start into 8 mm - 0.3 m of the stroboscopic samples within 300 periods (omega = 8.1
    / 8.9), so each keeps the arithmetic its recorded numbers were computed with. :func:`rhs`
    comes here when the flag is set (``mode`` is 0 on this path); ``pendulab.integrator.rig``
    hands this function to the integrator itself, since the general rhs's branches in front of
    it cost 15-20 % of a call through the integrator's function pointer
    (``benchmarks/kernel_cost.py``).
    """
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    Fem, _ = solenoid(t, taut_yM(y, X0, p), p)
    f1, f2, _, _ = friction_coefficients(y, X0d, p)
    A, b = _eom(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M])
    n = N_ACTIVE[conn]
    piv = np.empty(4, dtype=np.int64)
    for i in range(y.size):
        dydt[i] = 0.0
    # a zero pivot (l1 = 0 or L2 = 0 exactly: A singular) gives NaN, as a non-finite state does
    # through the solve: the integrator retries with a smaller step
    if not lu_factor_inplace(A, n, piv):
        for i in range(8):
            dydt[i] = np.nan
        return
    lu_solve_inplace(A, n, piv, b)
    for j in range(n):
        q = ACTIVE_TABLE[conn, j]
        dydt[q] = y[4 + q]
        dydt[4 + q] = b[j]


@njit(cache=True, error_model="numpy")
def _smooth_taut(t, y, p, qdd):
    """q'' of the taut rig with a smooth friction law into qdd (4,); returns (X0'', F_em)."""
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    Fem, _ = solenoid(t, taut_yM(y, X0, p), p)
    f1, f2, _, _ = friction_coefficients(y, X0d, p)
    _qdd_fast(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M], p[P.D1], p[P.D2], qdd)
    return X0dd, Fem


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def regular(y, p):
    """False where the mass matrix is singular (det A ~ l1^2 L2^2: l1 = 0 or L2 = 0), where
    LAPACK would raise. RK stages may probe l1 < 0 just past the bound; the equations stay
    regular there, so the event at l1 = 0 is located normally."""
    if y[0] == 0.0 or not np.isfinite(y[0]):
        return False
    if p[P.CONNECTION] == 0.0 and p[P.L20] + y[1] == 0.0:
        return False
    return True


@njit(cache=True, error_model="numpy")
def solve(A, b, y, p):
    """A^-1 b, or NaN (which the integrator treats as a failed trial step) when singular."""
    if not regular(y, p):
        return np.full(b.shape, np.nan)
    return solve_spd_inplace(A, b)  # A and b are temporaries of the generated equations


# active coordinates of each connection (spring, cable, none), padded with -1
ACTIVE_TABLE = np.array([[0, 1, 2, 3], [0, 2, 3, -1], [0, 2, -1, -1]], dtype=np.int64)
N_ACTIVE = np.array([4, 3, 2], dtype=np.int64)


@njit(cache=True, error_model="numpy")
def active_indices(conn):
    """Indices (into q) of the connection's coordinates: a view of a constant table."""
    return ACTIVE_TABLE[conn, : N_ACTIVE[conn]]


@njit(cache=True, error_model="numpy")
def taut_yM(y, X0, p):
    return p[P.LN] - p[P.S] - X0 - y[0]


# ---------------------------------------------------------------------------------------------
# Exact stick-slip friction (friction code 2): Karnopp-type switching with events.
#
# Slip: f_i = +-mu_i (exact sgn, constant within a mode). Stick of O2: l1'' = 0 (l1' held at
# exactly 0); stick of O1: v1' = 0, i.e. l1'' = -cs X0'' (M at rest); linked pulleys (both see
# l1') stick together. A stick constrains l1'', the other rows of A q'' = b (friction enters only
# the l1 row) give the other accelerations, and the frictionless l1 row gives the tension jump
# T_R the bearings must supply. The pulley law T_out = (2 + kappa)/(2 - kappa) T_in + Q is
# inverted for the stuck pulley's kappa in closed form; the stick holds while |f| <= mu_s =
# static_ratio * mu. Linked pulleys share the load in proportion to their capacities
# (f_i = lam mu_s,i, one quadratic for lam); the stick holds while |lam| <= 1.
# ---------------------------------------------------------------------------------------------

_HUGE = 1e30
# Event offsets: a switch fires when s_i v_i falls to -SS_SPEED_EPS (m/s) or the capacity
# margin to -SS_MARGIN_EPS, not at exactly 0. A new mode's event function thus starts strictly
# positive: at a tangency (the force just touches the capacity, a slip starts with zero
# acceleration) the motion may go either way, and a function starting at exactly 0 that turned
# negative would be lost in the integrator's re-fire window (1e-12 relative); with the offset it
# fires a moment later and the mode is decided again. Stuck speeds are reset to exactly 0.
SS_SPEED_EPS = 1e-12
SS_MARGIN_EPS = 1e-12


@njit(cache=True, error_model="numpy")
def _wraps(phi1):
    """sqrt(2 (1 - cos alpha_i)) of O1 (alpha1 = pi/2) and O2 (alpha2 = pi/2 - phi1)."""
    return math.sqrt(2.0), math.sqrt(max(2.0 * (1.0 - math.sin(phi1)), 0.0))


@njit(cache=True, error_model="numpy")
def _pulley(kappa, d, v):
    """(P, Q) of one pulley: T_out = P T_in + Q (N)."""
    return (2.0 + kappa) / (2.0 - kappa), 2.0 * d * v / (2.0 - kappa)


@njit(cache=True, error_model="numpy")
def _kappa_for_ratio(r):
    """kappa with (2 + kappa) / (2 - kappa) = r: the pulley law inverted (no viscous part)."""
    if not math.isfinite(r):
        return 2.0
    if r + 1.0 == 0.0:
        return _HUGE
    return 2.0 * (r - 1.0) / (r + 1.0)


@njit(cache=True, error_model="numpy")
def _coefficient(kappa, w):
    """f = kappa / w, or a huge value of kappa's sign where the wrap vanishes."""
    if w > 0.0 and abs(kappa) < _HUGE:
        return kappa / w
    if kappa == 0.0:
        return 0.0
    return math.copysign(_HUGE, kappa)


@njit(cache=True, error_model="numpy")
def _linked_lambda(r, a, b):
    """lam with P(lam a) P(lam b) = r, P(k) = (2 + k)/(2 - k): the root nearest 0 (signed huge
    when none exists); a, b >= 0 are the static capacities mu_s,i w_i of the two pulleys."""
    qa = a * b * (1.0 - r)
    qb = 2.0 * (a + b) * (1.0 + r)
    qc = 4.0 * (1.0 - r)
    if not math.isfinite(r):
        return _HUGE
    if qc == 0.0:
        return 0.0
    if qa == 0.0:
        if qb == 0.0:
            return math.copysign(_HUGE, r - 1.0)
        return -qc / qb
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return math.copysign(_HUGE, r - 1.0)
    q = -0.5 * (qb + math.copysign(math.sqrt(disc), qb))
    if q == 0.0:
        return math.copysign(_HUGE, r - 1.0)
    return qc / q


@njit(cache=True, error_model="numpy")
def ss_state(t, y, p, mode):
    """Stick-slip accelerations in a (taut) mode: q'' (4,), T0, T_R, F_em (N), f1, f2 (the slip
    values +-mu_i, or the coefficient a stuck pulley must supply) and the static capacity
    margins of O1, O2 (mu_s,i - |f_i|, or 1 - |lam| for linked pulleys; 1.0 when slipping)."""
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    Fem, _ = solenoid(t, taut_yM(y, X0, p), p)
    M, g, cs = p[P.M], p[P.G], p[P.CS]
    d1, d2 = p[P.D1], p[P.D2]
    mu1, mu2 = p[P.MU1], p[P.MU2]
    ms1, ms2 = p[P.LUGRE_STATIC] * mu1, p[P.LUGRE_STATIC] * mu2
    s1 = -1.0 if mode & NEG1 else 1.0
    s2 = -1.0 if mode & NEG2 else 1.0
    idx = active_indices(conn)
    n = idx.size
    qdd = np.zeros(4)
    margin1 = 1.0
    margin2 = 1.0
    stick = mode & STICK
    if stick == 0:
        f1, f2 = s1 * mu1, s2 * mu2
        A, b = _eom(conn, y, X0d, X0dd, Fem, f1, f2, p, M)
        sol = solve_small(A, b)
        for j in range(n):
            qdd[idx[j]] = sol[j]
        T0 = M * (g + X0dd + qdd[0]) - Fem
        T0n = T0 if p[P.ND] == 1.0 else M * g - Fem
        P1, Q1, P2, Q2 = pulley_tensions(y[2], y[4], X0d, f1, f2, d1, d2, cs)
        return qdd, T0, (P2 - 1.0) * T0n + Q2, Fem, f1, f2, margin1, margin2
    l1dd = 0.0 if stick & STICK2 else -cs * X0dd
    A0, b0 = _eom_d(conn, y, X0d, X0dd, Fem, 0.0, 0.0, p, M, 0.0, 0.0)
    qdd[0] = l1dd
    if n > 1:
        Ar = np.ascontiguousarray(A0[1:, 1:])
        br = b0[1:] - A0[1:, 0] * l1dd
        sol = solve_small(Ar, br)
        for j in range(1, n):
            qdd[idx[j]] = sol[j - 1]
    # the frictionless l1 row leaves exactly the tension jump the bearings must supply
    T_R = b0[0]
    for j in range(n):
        T_R -= A0[0, j] * qdd[idx[j]]
    T0 = M * (g + X0dd + l1dd) - Fem
    T0n = T0 if p[P.ND] == 1.0 else M * g - Fem
    w1, w2 = _wraps(y[2])
    target = T0n + T_R  # = P2 (P1 T0n + Q1) + Q2, the law's output tension
    if stick == STICK:
        r = target / T0n if T0n != 0.0 else (1.0 if target == 0.0 else math.inf)
        lam = _linked_lambda(r, ms1 * w1, ms2 * w2)
        f1, f2 = lam * ms1, lam * ms2
        if ms1 == 0.0 and ms2 == 0.0:
            f1 = f2 = lam
        margin1 = margin2 = 1.0 - abs(lam)
    elif stick == STICK2:
        f1 = s1 * mu1
        P1, Q1 = _pulley(f1 * w1, d1, cs * X0d + y[4])
        T1n = P1 * T0n + Q1
        r = target / T1n if T1n != 0.0 else (1.0 if target == 0.0 else math.inf)
        f2 = _coefficient(_kappa_for_ratio(r), w2)
        margin2 = ms2 - abs(f2)
    else:
        f2 = s2 * mu2
        P2, Q2 = _pulley(f2 * w2, d2, y[4])
        den = P2 * T0n
        r = (target - Q2) / den if den != 0.0 else (1.0 if target == Q2 else math.inf)
        f1 = _coefficient(_kappa_for_ratio(r), w1)
        margin1 = ms1 - abs(f1)
    return qdd, T0, T_R, Fem, f1, f2, margin1, margin2


@njit(cache=True, error_model="numpy")
def _set_stuck_speed(t, y, p, mode):
    """Make the stuck pulley's sliding speed exactly zero (y changed in place)."""
    if mode & STICK2:
        y[4] = 0.0
    elif mode & STICK1:
        X0, X0d, X0dd = excitation(t, p)
        y[4] = -p[P.CS] * X0d


@njit(cache=True, error_model="numpy")
def _speed_rate(t, y, p, mode, i):
    """dv_i/dt (m/s^2) of pulley i (1 or 2) in a mode."""
    out = ss_state(t, y, p, mode)
    if i == 1:
        X0, X0d, X0dd = excitation(t, p)
        return p[P.CS] * X0dd + out[0][0]
    return out[0][0]


@njit(cache=True, error_model="numpy")
def _with_slip(mode, i, s):
    """mode with pulley i (1, 2) slipping in direction s; linked: both pulleys."""
    neg = NEG1 if i == 1 else NEG2
    st = STICK1 if i == 1 else STICK2
    if i == 0:
        neg = NEG1 | NEG2
        st = STICK
    m = mode & ~(neg | st)
    if s < 0.0:
        m |= neg
    return m


@njit(cache=True, error_model="numpy")
def ss_release(t, y, p, mode, i):
    """Pulley i (0: the linked pair) just lost its stick: slip towards the unbalanced force."""
    out = ss_state(t, y, p, mode)
    f = out[4] if i == 1 else out[5]
    if i == 0:
        f = out[4] + out[5]
    return _with_slip(mode, i, 1.0 if f >= 0.0 else -1.0)


@njit(cache=True, error_model="numpy")
def ss_decide(t, y, p, mode, i):
    """Pulley i (1, 2; 0: the linked pair) is at rest now (its speed reached zero): stick if
    the static capacity holds, else slip the way the forces push (y's stuck speed set to 0)."""
    yy = y.copy()
    if i == 0:
        cand = (mode & ~(NEG1 | NEG2)) | STICK
        yy[4] = 0.0
        out = ss_state(t, yy, p, cand)
        if out[6] >= 0.0:
            y[4] = 0.0
            return cand
        sgn = 1.0 if out[4] + out[5] >= 0.0 else -1.0
        for s in (sgn, -sgn):
            cm = _with_slip(mode, 0, s)
            if s * _speed_rate(t, yy, p, cm, 1) > 0.0:
                y[4] = 0.0
                return cm
        y[4] = 0.0
        return _with_slip(mode, 0, sgn)
    sti = STICK1 if i == 1 else STICK2
    j = 2 if i == 1 else 1
    stj = STICK2 if i == 1 else STICK1
    if mode & stj:
        # both at rest for an instant: j keeps its stick and i slips on, or i takes it over
        for s in (1.0, -1.0):
            cm = _with_slip(mode, i, s)
            out = ss_state(t, y, p, cm)
            if (out[7] if j == 2 else out[6]) >= 0.0 and s * _speed_rate(t, y, p, cm, i) >= 0.0:
                return cm
        for s in (1.0, -1.0):
            cm = _with_slip(mode, j, s) | sti
            yy[:] = y
            _set_stuck_speed(t, yy, p, cm)
            out = ss_state(t, yy, p, cm)
            if (out[6] if i == 1 else out[7]) >= 0.0 and s * _speed_rate(t, yy, p, cm, j) >= 0.0:
                y[:] = yy
                return cm
        out = ss_state(t, y, p, mode)
        fj = out[5] if j == 2 else out[4]
        cm = _with_slip(mode, j, 1.0 if fj >= 0.0 else -1.0)
        s = 1.0 if _speed_rate(t, y, p, _with_slip(cm, i, 1.0), i) >= 0.0 else -1.0
        return _with_slip(cm, i, s)
    cand = (mode & ~(NEG1 if i == 1 else NEG2)) | sti
    _set_stuck_speed(t, yy, p, cand)
    out = ss_state(t, yy, p, cand)
    if (out[6] if i == 1 else out[7]) >= 0.0:
        y[:] = yy
        return cand
    f = out[4] if i == 1 else out[5]
    sgn = 1.0 if f >= 0.0 else -1.0
    for s in (sgn, -sgn):
        cm = _with_slip(mode, i, s)
        if s * _speed_rate(t, yy, p, cm, i) > 0.0:
            y[:] = yy
            return cm
    y[:] = yy
    return _with_slip(mode, i, sgn)


@njit(cache=True, error_model="numpy")
def ss_initial_mode(t, y, p):
    """Stick-slip mode of an initial state (y's stuck speed set exactly to zero)."""
    X0, X0d, X0dd = excitation(t, p)
    v1, v2 = cable_speeds(y, X0d, p)
    if p[P.SS_LINKED] == 1.0:
        if v2 != 0.0:
            return NEG1 | NEG2 if v2 < 0.0 else 0
        return ss_decide(t, y, p, 0, 0)
    mode = 0
    if v1 < 0.0 or (v1 == 0.0 and p[P.CS] * X0dd < 0.0):
        mode |= NEG1
    if v2 < 0.0:
        mode |= NEG2
    if v2 == 0.0:
        mode = ss_decide(t, y, p, mode, 2)
    if v1 == 0.0 and not mode & STICK2:
        mode = ss_decide(t, y, p, mode, 1)
    return mode


@njit(cache=True, error_model="numpy")
def _ss_events(t, y, p, mode, g):
    """Events 4, 5 of the stick-slip model (and the tension event 2)."""
    out = ss_state(t, y, p, mode)
    g[2] = out[1]
    X0, X0d, X0dd = excitation(t, p)
    v1, v2 = cable_speeds(y, X0d, p)
    s1 = -1.0 if mode & NEG1 else 1.0
    s2 = -1.0 if mode & NEG2 else 1.0
    if p[P.SS_LINKED] == 1.0:
        g[4] = 1.0
        g[5] = out[6] + SS_MARGIN_EPS if mode & STICK else s2 * v2 + SS_SPEED_EPS
        return
    g[4] = out[6] + SS_MARGIN_EPS if mode & STICK1 else s1 * v1 + SS_SPEED_EPS
    g[5] = out[7] + SS_MARGIN_EPS if mode & STICK2 else s2 * v2 + SS_SPEED_EPS


@njit(cache=True, error_model="numpy")
def _ss_jump(t, y, p, mode, k):
    i = 1 if k == EV_PULLEY1 else 2
    if p[P.SS_LINKED] == 1.0:
        if mode & STICK:
            return ss_release(t, y, p, mode, 0)
        return ss_decide(t, y, p, mode, 0)
    if mode & (STICK1 if i == 1 else STICK2):
        return ss_release(t, y, p, mode, i)
    return ss_decide(t, y, p, mode, i)


@njit(cache=True, error_model="numpy")
def accelerations(t, y, p, mode):
    """q'' (4,), cable tension at M T0 (N), friction jump T_R (N), F_em (N), f1, f2.

    In SLACK mode the cable carries nothing: T0 = T_R = 0 and m1, m2 move as if M = 0.
    """
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    qdd = np.zeros(4)
    if mode & SLACK:
        yM = y[int(p[P.IDX_YM])]
        Fem, _ = solenoid(t, yM, p)
        _qdd_fast(conn, y, X0d, X0dd, 0.0, 0.0, 0.0, p, 0.0, 0.0, 0.0, qdd)
        return qdd, 0.0, 0.0, Fem, 0.0, 0.0
    if p[P.FRICTION] == 2.0:
        out = ss_state(t, y, p, mode)
        return out[0], out[1], out[2], out[3], out[4], out[5]
    Fem, _ = solenoid(t, taut_yM(y, X0, p), p)
    f1, f2, _, _ = friction_coefficients(y, X0d, p)
    _qdd_fast(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M], p[P.D1], p[P.D2], qdd)
    M, g = p[P.M], p[P.G]
    T0 = M * (g + X0dd + qdd[0]) - Fem
    T0n = T0 if p[P.ND] == 1.0 else M * g - Fem
    P1, Q1, P2, Q2 = pulley_tensions(y[2], y[4], X0d, f1, f2, p[P.D1], p[P.D2], p[P.CS])
    T_R = (P2 - 1.0) * T0n + Q2
    return qdd, T0, T_R, Fem, f1, f2


@njit(cache=True, error_model="numpy")
def rhs(t, y, p, mode, dydt):
    """dy/dt of the rig in ``mode`` (the state layout of the module docstring)."""
    if p[P.ANALYSIS_PATH] == 1.0:
        rhs_analysis(t, y, p, mode, dydt)
        return
    if mode & SLACK or p[P.FRICTION] == 2.0:
        qdd, T0, T_R, Fem, f1, f2 = accelerations(t, y, p, mode)
        for i in range(4):
            dydt[4 + i] = qdd[i]
    else:
        # the hot path of every analysis: no tensions, no temporary arrays of its own
        X0dd, Fem = _smooth_taut(t, y, p, dydt[4:8])
    for i in range(4):
        dydt[i] = y[4 + i]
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


@njit(cache=True, error_model="numpy")
def section_value(y, p):
    """The Poincare hyperplane's value n . y - c (1.0, never zero, when no section is set)."""
    if p[P.SECTION_ON] != 1.0:
        return 1.0
    acc = -p[P.SECTION_OFFSET]
    for i in range(8):
        acc += p[P.SECTION_NORMAL + i] * y[i]
    return acc


@njit(cache=True, error_model="numpy")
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
        if p[P.FRICTION] == 2.0:
            _ss_events(t, y, p, mode, g)
        elif p[P.ANALYSIS_PATH] == 1.0 and p[P.CABLE_UNILATERAL] == 0.0:
            # a bilateral cable's tension sign change is only recorded (jump keeps the motion);
            # the analyses do not record it, and its solve was most of the events' cost
            g[2] = 1.0
        else:
            qdd = np.empty(4)
            X0dd, Fem = _smooth_taut(t, y, p, qdd)
            g[2] = p[P.M] * (p[P.G] + X0dd + qdd[0]) - Fem  # T0, as in accelerations
    if p[P.FRICTION] != 2.0 or mode & SLACK:
        g[4] = 1.0
        g[5] = 1.0
    g[3] = section_value(y, p)


@njit(cache=True, error_model="numpy")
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
    w = solve(A, e0, y, p)  # A^-1 G_q^T (l1 is the first active coordinate)
    iy = int(p[P.IDX_YM])
    M = p[P.M]
    rate = y[4] + y[iy + 1] + X0d
    lam = rate / (w[0] + 1.0 / M)
    for j in range(n):
        y[4 + idx[j]] -= w[j] * lam
    y[iy + 1] -= lam / M


@njit(cache=True, error_model="numpy")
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
    if (k == EV_PULLEY1 or k == EV_PULLEY2) and p[P.FRICTION] == 2.0:
        return _ss_jump(t, y, p, mode, k)
    return mode


@njit(cache=True, error_model="numpy")
def jacobian(t, y, p, J):
    """d f / d y (8 x 8) of the taut rig with smooth friction, from the generated derivatives:
    one LU of the mass matrix serves the accelerations and all columns."""
    conn = int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    Fem, dF_dyM = solenoid(t, taut_yM(y, X0, p), p)
    f1, f2, df1, df2 = friction_coefficients(y, X0d, p)
    A, b = _eom(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M])
    dA_dy, db_dy, dA_df, db_df, db_dF = _jac(conn, y, X0d, X0dd, Fem, f1, f2, p)
    n = N_ACTIVE[conn]
    idx = ACTIVE_TABLE[conn]  # the first n entries
    piv = np.empty(4, dtype=np.int64)
    for i in range(8):
        for j in range(8):
            J[i, j] = 0.0
    # a singular A (l1 = 0 or L2 = 0 exactly) has a zero pivot: NaN, as in rhs_analysis
    if not lu_factor_inplace(A, n, piv):
        for i in range(8):
            for j in range(8):
                J[i, j] = np.nan
        return
    qdd = b.copy()
    lu_solve_inplace(A, n, piv, qdd)
    for j in range(n):
        J[idx[j], 4 + idx[j]] = 1.0
    col_rhs = np.empty(n)
    # d qdd / d x_m = A^-1 (db/dx_m - dA/dx_m qdd): the chain rule of A qdd = b; reduced state
    # index m -> full column: m < n the coordinate idx[m], else the rate 4 + idx[m - n]
    for m in range(2 * n):
        col = idx[m] if m < n else 4 + idx[m - n]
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
        lu_solve_inplace(A, n, piv, col_rhs)
        for i in range(n):
            J[4 + idx[i], col] = col_rhs[i]


def tangent_size(k: int) -> int:
    """Length of the :func:`rhs_tangent` state for ``k`` tangent vectors."""
    return 8 + 8 * k + 1


@njit(cache=True, error_model="numpy")
def rhs_tangent(t, Y, p, mode, dYdt):
    """The state (8), ``k`` tangent vectors (8 x k, row-major: ``Phi' = J Phi``) and one last
    component whose rate is tr J: its increase over an interval is the exact integral of the
    phase-space contraction rate, so the sum of the exponents can be checked against it
    (Liouville) to integration accuracy. Taut rig, smooth friction (as :func:`jacobian`)."""
    k = (Y.size - 9) // 8
    if p[P.ANALYSIS_PATH] == 1.0:
        rhs_analysis(t, Y[:8], p, mode, dYdt[:8])
    else:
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


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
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
        if mode & STICK1:  # a stuck bearing does no work (its speed is zero up to round-off)
            v1 = 0.0
        if mode & STICK2:
            v2 = 0.0
        T0n = T0 if p[P.ND] == 1.0 else p[P.M] * p[P.G] - Fem
        P1, Q1, P2, Q2 = pulley_tensions(y[2], y[4], X0d, f1, f2, p[P.D1], p[P.D2], p[P.CS])
        T1 = P1 * T0n + Q1 - T0n + T0
        T2 = T0 + T_R
        out[i, 13] = 0.0 if mode & SLACK else (T1 - T0) * v1 + (T2 - T1) * v2
        out[i, 14] = p[P.C] * y[5] ** 2 if p[P.CONNECTION] == 0.0 else 0.0
        out[i, 15] = Fem * -out[i, 12]  # solenoid power: upward force times upward speed


@njit(cache=True, error_model="numpy")
def friction_jump(phi1, l1d, X0d, T0n, p):
    """T_R = T2 - T0 (N) for the smooth friction laws, given the normal tension T0n (N)."""
    model = int(p[P.FRICTION])
    if model == 0:
        return 0.0
    y = np.zeros(8)
    y[2] = phi1
    y[4] = l1d
    f1, f2, _, _ = friction_coefficients(y, X0d, p)
    P1, Q1, P2, Q2 = pulley_tensions(phi1, l1d, X0d, f1, f2, p[P.D1], p[P.D2], p[P.CS])
    return (P2 - 1.0) * T0n + Q2
