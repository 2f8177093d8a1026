"""Exact stick-slip (Karnopp-type) pulley-bearing friction, switched by events.

The sliding speeds are v1 = cs X0' + l1' over the fixed pulley O1 and v2 = l1' over the moving
pulley O2 (cs = 1 for ``cable_speed = "per_pulley"``, 0 for the paper's l1' at both). Each
bearing is in one of three states, held as bit flags in the integrator's mode
(defined here, with the compiled law; the kernel imports both):

- slip (+ or -): f_i = +-mu_i exactly (no regularization), constant within the mode; the mode
  ends when v_i crosses zero (event 4 / 5, located by Brent's method on the dense output);
- stick of O2 (``STICK2``): l1'' = 0 and l1' = 0 exactly, so l1 is exactly constant (the
  paper's "stick phase"); stick of O1 (``STICK1``): v1' = 0, i.e. M is at rest and
  l1'' = -cs X0''. The remaining rows of A q'' = b give the other accelerations, the
  frictionless l1 row the tension jump the bearing must supply, and the pulley law (linear-
  fractional in kappa) is inverted in closed form for the needed coefficient f_i. The stick ends
  (event) when |f_i| exceeds the static capacity mu_s,i = static_ratio * mu_i; the bearing then
  slips towards the unbalanced force.
- When both pulleys see the same speed (cable_speed "paper", or no slider motion) they stick
  and slip together; the load of a common stick is shared in proportion to the capacities
  (f_i = lam mu_s,i) and the stick holds while |lam| <= 1. With a moving slider and per-pulley
  speeds, only one bearing can stick at a time (both stuck would need X0' = 0); when the other
  one's speed reaches zero meanwhile, it either slips on in the new direction (the stuck one
  keeping its stick if it can) or takes the stick over.

At a zero crossing the next state is chosen by :func:`ss_decide`: stick if the static
capacity holds, otherwise slip in the direction the forces push (checked against
the sign of dv_i/dt). No tanh anywhere: the adaptive integrator only sees smooth dynamics
within each mode, so its step size never collapses the way it does on a plain sgn.

The bilateral cable only (a unilateral cable with stick-slip is refused by the reference
backend). The Jacobian / variational equations of the reference are those of the smooth law and
do not apply to this model.

The kernel (:mod:`pendulab.models.kernel`) takes from here the accelerations of a mode
(:func:`ss_state`), the switch functions (:func:`event_values`) and the next mode at a switch
(:func:`switch`); the integration itself is the reference backend's (``integrate_stick_slip``
there starts it in the mode :func:`ss_initial_mode` finds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from pendulab.models import parameters as P
from pendulab.models.generated.equations import pulley_tensions
from pendulab.models.linalg import solve_small
from pendulab.models.rig_terms import (
    active_indices,
    cable_speeds,
    excitation,
    solenoid,
    taut_equations,
    taut_yM,
)

# Mode bits of the stick-slip law (the kernel's SLACK is bit 1)
STICK1 = 2  # bearing of O1 sticks (v1 = cs X0' + l1' = 0: M at rest)
STICK2 = 4  # bearing of O2 sticks (v2 = l1' = 0: l1 exactly constant)
NEG1 = 8  # O1 slips with v1 < 0 (f1 = -mu1); clear: +mu1
NEG2 = 16  # O2 slips with v2 < 0 (f2 = -mu2); clear: +mu2
STICK = STICK1 | STICK2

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
        A, b = taut_equations(conn, y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2)
        sol = solve_small(A, b)
        for j in range(n):
            qdd[idx[j]] = sol[j]
        T0 = M * (g + X0dd + qdd[0]) - Fem
        T0n = T0 if p[P.ND] == 1.0 else M * g - Fem
        P1, Q1, P2, Q2 = pulley_tensions(y[2], y[4], X0d, f1, f2, d1, d2, cs)
        return qdd, T0, (P2 - 1.0) * T0n + Q2, Fem, f1, f2, margin1, margin2
    l1dd = 0.0 if stick & STICK2 else -cs * X0dd
    A0, b0 = taut_equations(conn, y, X0d, X0dd, Fem, 0.0, 0.0, p, M, 0.0, 0.0)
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
def event_values(t, y, p, mode):
    """(T0 in N, switch function of O1, switch function of O2) in a taut mode.

    A switch function falls through 0 where the pulley's state changes: slipping, s_i v_i
    (m/s) reaches -SS_SPEED_EPS; sticking, the capacity margin reaches -SS_MARGIN_EPS. Linked
    pulleys switch on the second function only (the first stays 1.0).
    """
    out = ss_state(t, y, p, mode)
    X0, X0d, X0dd = excitation(t, p)
    v1, v2 = cable_speeds(y, X0d, p)
    s1 = -1.0 if mode & NEG1 else 1.0
    s2 = -1.0 if mode & NEG2 else 1.0
    if p[P.SS_LINKED] == 1.0:
        g2 = out[6] + SS_MARGIN_EPS if mode & STICK else s2 * v2 + SS_SPEED_EPS
        return out[1], 1.0, g2
    g1 = out[6] + SS_MARGIN_EPS if mode & STICK1 else s1 * v1 + SS_SPEED_EPS
    g2 = out[7] + SS_MARGIN_EPS if mode & STICK2 else s2 * v2 + SS_SPEED_EPS
    return out[1], g1, g2


@njit(cache=True, error_model="numpy")
def switch(t, y, p, mode, i):
    """The next mode after pulley i's (1 or 2) switch function fired (y's stuck speed set)."""
    if p[P.SS_LINKED] == 1.0:
        if mode & STICK:
            return ss_release(t, y, p, mode, 0)
        return ss_decide(t, y, p, mode, 0)
    if mode & (STICK1 if i == 1 else STICK2):
        return ss_release(t, y, p, mode, i)
    return ss_decide(t, y, p, mode, i)


@dataclass(frozen=True)
class StickSlip:
    """Exact stick-slip law of both bearings: kinetic mu (-), static mu_s = static_ratio * mu,
    viscous d (N s/m) per pulley [O1, O2]."""

    mu: tuple[float, float]
    mu_static: tuple[float, float]
    d: tuple[float, float]
    cable_speed: str
    p: np.ndarray

    @classmethod
    def from_scenario(cls, scenario) -> StickSlip:
        f = scenario.friction
        sc = scenario if f.model == "stick_slip" else scenario.replace(
            **{"friction.model": "stick_slip"})
        mu = tuple(float(m) for m in f.mu)
        return cls(mu, tuple(f.static_ratio * m for m in mu), tuple(float(x) for x in f.d),
                   f.cable_speed, P.pack(sc).p)

    def slip_coefficient(self, v: float, pulley: int) -> float:
        """Signed kinetic coefficient of a slipping bearing (pulley 1 or 2) at speed v (m/s)."""
        return float(np.sign(v)) * self.mu[pulley - 1]

    def initial_mode(self, t: float, y) -> int:
        """The integrator mode (bit flags) of an initial state; y's stuck speed is zeroed."""
        y = np.ascontiguousarray(y, dtype=float)
        return int(ss_initial_mode(float(t), y, self.p))

    def state(self, t: float, y, mode: int) -> dict[str, object]:
        """Accelerations, tensions (N), coefficients and capacity margins in a mode."""
        y = np.ascontiguousarray(y, dtype=float)
        qdd, T0, T_R, Fem, f1, f2, m1, m2 = ss_state(float(t), y, self.p, int(mode))
        return {"qdd": qdd, "T0": T0, "T_R": T_R, "F_em": Fem, "f1": f1, "f2": f2,
                "margin1": m1, "margin2": m2}


def stick_intervals(t: np.ndarray, modes: np.ndarray, bit: int = STICK2
                    ) -> list[tuple[float, float]]:
    """(start, end) times (s) of the output samples whose mode holds ``bit``."""
    on = (np.asarray(modes) & bit) != 0
    out = []
    i = 0
    n = on.size
    while i < n:
        if on[i]:
            j = i
            while j + 1 < n and on[j + 1]:
                j += 1
            out.append((float(t[i]), float(t[j])))
            i = j + 1
        else:
            i += 1
    return out
