"""Inelastic re-tension jerks of the rig's ropes, with the impulsive limit of pulley friction.

Two ropes can go slack and re-tension (docs/physics.md, "Cable slack: the hybrid model" and
"The m1-m2 cable link"):

- the main cable (``rig.cable = "unilateral"``): when its slack path length reaches Ln, an
  impulse J0 (N s) acts upward on M and the impulse J2 along the cable on m1;
- the m1-m2 rope (``rig.connection = "cable"``, ``rig.link = "unilateral"``): when the distance
  m1-m2 reaches l20, an impulse J_L pulls m1 and m2 together; with the main cable taut it also
  jerks M through the cable, J0 = M (change of l1').

Across each pulley the impulses obey the impulsive limit of the smooth tension law: finite
forces (the viscous bearing term d v, gravity, the solenoid) carry no impulse, so the law
T_i = T_{i-1} + f_i (T_i + T_{i-1}) / 2 * w_i becomes J_i = P_i J_{i-1} with the same
P_i = (2 + kappa_i) / (2 - kappa_i) (``models/derivation.py``, ``pulley_factors``), and
J2 = P J0. The friction coefficients f_i are the smooth law's at the mean sliding speed over
the jerk (the speeds are linear in the impulse for constant f_i; a fixed-point iteration finds
the mean), the Coulomb limit mu_i sgn(v) where |v| >> eps. Without friction J2 = J0.

Each jerk records its energy balance: the change of the rig's energy equals the slider's work
minus what the jerk dissipates (the pulleys' friction, the inelastic closure of each rope),
all evaluated exactly from the impulses and the mean velocities (``JERK_*`` below;
``tests/test_jerk.py`` closes it to round-off).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pendulab.models import parameters as P
from pendulab.models.friction.coulomb_viscous import tanh_coefficients
from pendulab.models.friction.lugre import lugre_coefficients
from pendulab.models.generated.equations import pulley_tensions
from pendulab.models.linalg import solve_spd_inplace
from pendulab.models.rig_terms import active_indices, excitation, impulse_mass_matrix

# which rope re-tensions
JERK_CABLE, JERK_LINK = 0, 1
# the record of one jerk (``jerk``'s ``out``): impulses (N s), energies (J), coefficients (-)
(JERK_J0, JERK_J1, JERK_J2, JERK_JL, JERK_W_SLIDER, JERK_D_FRICTION, JERK_D_CABLE,
 JERK_D_LINK, JERK_F1, JERK_F2) = range(10)
N_JERK = 10
# fixed-point iterations for the friction coefficients at the jerk's mean sliding speed; the
# coefficients enter only through P_i ~ 1 +- mu_i, so a few suffice
JERK_ITERATIONS = 8


@njit(cache=True, error_model="numpy")
def impulse_coefficients(y, v1, v2, p):
    """The friction coefficients f1, f2 (-) of an impulse at the law's sliding speeds v1, v2
    (m/s): the regularized law's (also for stick-slip: a jerk slips), LuGre's at its present
    bristle states (they do not move during an impulse), 0 without friction."""
    law = p[P.FRICTION]
    if law == P.FRICTION_COULOMB_VISCOUS or law == P.FRICTION_STICK_SLIP:
        f1, f2, _, _ = tanh_coefficients(v1, v2, p)
        return f1, f2
    if law == P.FRICTION_LUGRE:
        return lugre_coefficients(y, v1, v2, p)
    return 0.0, 0.0


@njit(cache=True, error_model="numpy")
def _impulses(conn, y, X0d, f1, f2, p, main_slack, which, rate):
    """(w, J0, J2, J_L) for given f1, f2: w = A^-1 e (the velocity change per unit impulse on
    the rope's coordinate), the cable's impulses at M and at m1 and the link's (N s). ``rate``:
    the closing rate (m/s) the jerk removes."""
    n = active_indices(conn).size
    M = p[P.M]
    A = impulse_mass_matrix(conn, y, X0d, f1, f2, p, 0.0 if main_slack else M)
    e = np.zeros(n)
    e[0 if which == JERK_CABLE else 1] = 1.0  # l1 first; l2 second in the slack-link system
    w = solve_spd_inplace(A, e)
    _, _, Ptot, _ = pulley_tensions(y[2], y[4], X0d, f1, f2, 0.0, 0.0, p[P.CS])
    if which == JERK_CABLE:
        # closure: rate - (w_l1 P + 1/M) J0 = 0 (m1 gets P J0, M gets J0)
        J0 = rate / (w[0] * Ptot + 1.0 / M)
        return w, J0, Ptot * J0, 0.0
    JL = rate / w[1]
    J0 = 0.0 if main_slack else -M * w[0] * JL  # M's momentum follows l1' on a taut cable
    return w, J0, Ptot * J0, JL


@njit(cache=True, error_model="numpy")
def jerk(t, y, p, main_slack, link_slack, which, out):
    """The inelastic re-tension of rope ``which`` at time t (s): y changed in place.

    ``main_slack`` / ``link_slack``: the ropes' states before the jerk (the re-tensioning rope
    is slack). Afterwards the rope's closing rate is zero: the main cable's
    yM' + X0' + l1' (M's states yM, yM' at p[IDX_YM]) or the link's l2'. ``out`` (``N_JERK``)
    receives the impulses, the friction coefficients and the energy balance terms: slider
    work X0' (J1 - J2 sin phi1), pulley friction (J1 - J0) v1 + (J2 - J1) v2 at the mean true
    sliding speeds v1 = X0' + l1', v2 = l1', and the ropes' inelastic losses J0 r / 2,
    J_L l2' / 2 (r, l2': the closing rates before the jerk).
    """
    conn = 0 if link_slack else int(p[P.CONNECTION])
    X0, X0d, X0dd = excitation(t, p)
    idx = active_indices(conn)
    n = idx.size
    iy = int(p[P.IDX_YM])
    l1d0 = y[4]
    if which == JERK_CABLE:
        rate = y[4] + y[iy + 1] + X0d
        sliding = True
    else:
        rate = y[5]
        sliding = not main_slack  # a slack main cable carries no impulse over the pulleys
    sliding = sliding and p[P.FRICTION] != P.FRICTION_NONE
    f1, f2 = 0.0, 0.0
    w, J0, J2, JL = _impulses(conn, y, X0d, f1, f2, p, main_slack, which, rate)
    if sliding:
        for _ in range(JERK_ITERATIONS):
            imp = J2 if which == JERK_CABLE else JL
            l1m = l1d0 - 0.5 * w[0] * imp  # mean l1' over the jerk
            g1, g2 = impulse_coefficients(y, p[P.CS] * X0d + l1m, l1m, p)
            if g1 == f1 and g2 == f2:
                break
            f1, f2 = g1, g2
            w, J0, J2, JL = _impulses(conn, y, X0d, f1, f2, p, main_slack, which, rate)
    imp = J2 if which == JERK_CABLE else JL
    for j in range(n):
        y[4 + idx[j]] -= w[j] * imp
    if which == JERK_CABLE:
        y[iy + 1] -= J0 / p[P.M]
    P1, _, _, _ = pulley_tensions(y[2], l1d0, X0d, f1, f2, 0.0, 0.0, p[P.CS])
    J1 = P1 * J0
    l1m = 0.5 * (l1d0 + y[4])
    out[JERK_J0], out[JERK_J1], out[JERK_J2], out[JERK_JL] = J0, J1, J2, JL
    out[JERK_W_SLIDER] = X0d * (J1 - J2 * math.sin(y[2]))
    out[JERK_D_FRICTION] = (J1 - J0) * (X0d + l1m) + (J2 - J1) * l1m
    out[JERK_D_CABLE] = 0.5 * J0 * rate if which == JERK_CABLE else 0.0
    out[JERK_D_LINK] = 0.5 * JL * rate if which == JERK_LINK else 0.0
    out[JERK_F1], out[JERK_F2] = f1, f2
