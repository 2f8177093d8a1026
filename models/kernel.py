"""The rig's equations as compiled kernels: right-hand side, events, jumps, Jacobian.

State y (length ``p[N_STATE]``): [l1, l2, phi1, phi2, l1', l2', phi1', phi2'] (m, rad, m/s,
rad/s), then [yM, yM'] when the cable is unilateral (used only while slack), then the LuGre
bristle states [z1, z2] (m). Unused coordinates of the reduced connections ("cable": l2 = 0,
"none": l2 = phi2 = 0) stay at zero with zero rate.

Modes (bit flags): ``SLACK`` (unilateral cable, no tension: M falls on its own; the generated
equations with M = 0 and no cable force describe m1 and m2). The exact stick-slip friction
(``P.FRICTION_STICK_SLIP``, compiled in :mod:`pendulab.models.friction.stick_slip`) adds
``STICK1`` / ``STICK2`` (the bearing of O1 / O2 sticks: v1 = 0, i.e. M at
rest, / v2 = l1' = 0) and ``NEG1`` / ``NEG2`` (slip direction at O1 / O2 negative: f_i = -mu_i;
clear: +mu_i). When both pulleys see the same speed (``p[SS_LINKED]``) they stick together
(``STICK1 | STICK2``) and slip together. Events: 0 l1 at its lower bound
``p[P.L1_MIN]`` (m1 touches the moving pulley),
1 l1 at its upper bound Ln - s - X0 (or M at its pulley while slack), 2 the cable goes slack
(T0 falls through 0) / re-tensions (its path length reaches Ln), 3 an optional Poincare
hyperplane, 4 / 5 the stick-slip switch of O1 / O2 (slipping: s_i v_i falls through 0; sticking:
the static capacity margin falls through 0; linked pulleys use event 5 only), 6 the m1-m2 rope
of connection "cable" (``p[P.LINK_UNILATERAL]``) goes slack (its tension falls through 0: mode
``LINK_SLACK``, m2 free) / re-tensions (l2 rises through 0). Jumps: the bounds end the run;
re-tensioning either rope is an inelastic jerk with the pulleys' impulsive friction
(:mod:`pendulab.models.jerk`); a stick-slip switch picks the next mode
(``stick_slip.ss_decide``) and sets the stuck speed exactly to zero.

The analysis path (``p[ANALYSIS_PATH] = 1``, set by :mod:`pendulab.integrator.rig` for the
analyses of a smooth-friction, bilateral-cable rig): :func:`rhs` solves by one pivoted LU
(:func:`rhs_analysis` says why there are two arithmetics) and :func:`events` has no tension
event. The hot path of
:func:`rhs` (taut, smooth friction) computes the accelerations only, not the tensions;
:func:`jacobian` factors the mass matrix once for the accelerations and all eight columns;
:func:`rhs_tangent` adds k tangent vectors and the tr J integral (Lyapunov spectra).
The analysis path of the spring link allocates nothing per call (the scalar generated
equations and ``linalg.lu_solve4`` / ``lu_factor4``, the array LU's operations in the same
order: the same bits, ``tests/test_kernel_speed.py``); :func:`analysis_rhs` hands the
integrator :func:`rhs_analysis_sine_tanh`, the Fig. 8 / 9 scenario class compiled without the
branches on run-constant parameters, where it applies; the tangent equations take the state's
rates from the Jacobian's own solve. ``benchmarks/kernel_cost.py`` measures the cost of each,
``benchmarks/limit_loop.py`` the ceiling (a minimal DOPRI5 loop over the same equations).

Compiled only what a run uses: :func:`rhs`, :func:`events`, :func:`jump` and
:func:`diagnostics` hold every path; the spring link's variants (:func:`rhs_spring`,
:func:`events_spring`, :func:`diagnostics_spring`; ``jump_smooth`` / ``jump_bilateral``) share
their bodies with the branches on the exact stick-slip law, the analysis path, the m1-m2 rope
and the cable's re-tension behind an argument that is None for them, which numba prunes before
typing, and are handed their connection's equations as a connection code that numba sees as a
constant (``literally``; :func:`connection_qdd` and :func:`connection_energy` pick the
connection's functions when the caller is compiled), so neither those paths nor the other
connections' equations are compiled for a spring-linked run (``benchmarks/compile_profile.py``).
The plain variants (:func:`rhs_plain`, :func:`events_plain`, :func:`diagnostics_plain`, for
:func:`plain_class`: a taut bilateral cable, no coils, no friction or the tanh law, what a
fresh clone's first run uses) leave out the slack cable, the solenoid and the LuGre law as
well, behind a second such argument.
:func:`events_analysis` is the analysis path's events, without a tension solve;
:func:`rhs_tangent_spring` the spring link's tangent equations alone
(:func:`tangent_rhs`). :func:`reference_functions` picks them in Python for a parameter vector;
the tangent equations' spring Jacobian takes its column sums from the generated
``jac_spring_columns`` (scalars: no derivative arrays per call).
"""

from __future__ import annotations

import math

import numpy as np
from numba import literally, njit, types
from numba.extending import overload

from pendulab.models import parameters as P
from pendulab.models.friction.coulomb_viscous import tanh_coefficients
from pendulab.models.friction.lugre import lugre_coefficients, lugre_zdot
from pendulab.models.friction.stick_slip import STICK1, STICK2, ss_state
from pendulab.models.friction.stick_slip import event_values as ss_event_values
from pendulab.models.friction.stick_slip import switch as ss_switch
from pendulab.models.generated.equations import (
    energy_cable,
    energy_none,
    energy_spring,
    eom_cable_scalars,
    eom_none_scalars,
    eom_spring_scalars,
    jac_cable,
    jac_none,
    jac_spring,
    jac_spring_columns,
    pulley_tensions,
)
from pendulab.models.jerk import JERK_CABLE, JERK_J0, JERK_LINK, N_JERK, jerk
from pendulab.models.linalg import (
    lu_factor4,
    lu_factor_inplace,
    lu_solve4,
    lu_solve4_factored,
    lu_solve_inplace,
    solve_spd_inplace,
    solve_sym2,
    solve_sym3,
    solve_sym4,
)
from pendulab.models.rig_terms import (
    ACTIVE_TABLE,
    N_ACTIVE,
    cable_speeds,
    excitation,
    slack_link_scalars,
    solenoid,
    taut_equations,
    taut_yM,
    tension_jump,
)

SLACK = 1
# the m1-m2 rope of connection "cable" (p[LINK_UNILATERAL] = 1) is slack: m2 moves freely at the
# distance l20 + l2 (l2 < 0) from m1, the spring connection's equations with k = c = 0
LINK_SLACK = 32
# The stick-slip law's mode bits (STICK1, STICK2, NEG1, NEG2; STICK = STICK1 | STICK2) live in
# models/friction/stick_slip.py, next to the law.
N_EVENTS = 7
EV_L1_LOWER, EV_L1_UPPER, EV_CABLE, EV_SECTION, EV_PULLEY1, EV_PULLEY2, EV_LINK = range(7)
DIRECTIONS = np.array([-1, -1, -1, 0, -1, -1, -1], dtype=np.int64)
# connection codes for the compiled variants (connection_qdd): the spring link, or p's own
CONN_SPRING = P.CONNECTION_CODES["spring"]
CONN_ANY = -1
# status codes returned through jump (as negative numbers)
STATUS_L1_LOWER = 1
STATUS_L1_UPPER = 2




@njit(cache=True, error_model="numpy")
def friction_coefficients(y, X0d, p):
    """Signed friction coefficients f1, f2 and df_i / dv_i (s/m) of the smooth laws.

    The stick-slip law answers with its tanh approximation here (used by the Jacobian and by
    engines, which do not carry the exact law); its exact coefficients come from its modes.
    """
    law = p[P.FRICTION]
    v1, v2 = cable_speeds(y, X0d, p)
    if law == P.FRICTION_COULOMB_VISCOUS or law == P.FRICTION_STICK_SLIP:
        return tanh_coefficients(v1, v2, p)
    if law == P.FRICTION_LUGRE:
        f1, f2 = lugre_coefficients(y, v1, v2, p)
        return f1, f2, 0.0, 0.0
    return 0.0, 0.0, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def _friction(y, X0d, p, extras):
    """:func:`friction_coefficients`; ``extras`` None: the plain variants' laws only (none,
    tanh; :func:`reference_functions`), so the LuGre law is not compiled into them."""
    if extras is None:
        if p[P.FRICTION] == P.FRICTION_COULOMB_VISCOUS:
            v1, v2 = cable_speeds(y, X0d, p)
            return tanh_coefficients(v1, v2, p)
        return 0.0, 0.0, 0.0, 0.0
    return friction_coefficients(y, X0d, p)


@njit(cache=True, error_model="numpy")
def _coil_force(t, yM, p, extras):
    """:func:`rig_terms.solenoid`; ``extras`` None: the plain variants' coils are off (the
    solenoid's (0, 0), its table lookup not compiled into them)."""
    if extras is None:
        return 0.0, 0.0
    return solenoid(t, yM, p)


@njit(cache=True, error_model="numpy")
def _eom(conn, y, X0d, X0dd, Fem, f1, f2, p, M):
    """(A, b) of the active coordinates; M = 0 gives the slack cable (no pulley forces)."""
    if M == 0.0:
        return taut_equations(conn, y, X0d, X0dd, Fem, f1, f2, p, M, 0.0, 0.0)
    return taut_equations(conn, y, X0d, X0dd, Fem, f1, f2, p, M, p[P.D1], p[P.D2])



@njit(cache=True, error_model="numpy")
def _qdd_spring(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd):
    """q'' into qdd (4,) of the spring link from the scalar generated equations and a scalar
    symmetric solve: the allocation-free hot path of the right-hand side (same numbers as
    _eom + solve). NaN where the mass matrix is singular (:func:`regular`)."""
    if not regular(y, p):
        qdd[:] = np.nan
        return
    e = eom_spring_scalars(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0d, X0dd, Fem,
                           f1, f2, M, p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G],
                           p[P.S], p[P.LN], d1, d2, p[P.ND], p[P.CS])
    x0, x1, x2, x3 = solve_sym4(e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7], e[8],
                                e[9], e[10], e[11], e[12], e[13])
    qdd[0], qdd[1], qdd[2], qdd[3] = x0, x1, x2, x3


@njit(cache=True, error_model="numpy")
def _qdd_cable(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd):
    """:func:`_qdd_spring` of the cable connection (the rigid m1-m2 link: l2'' = 0)."""
    if not regular(y, p):
        qdd[:] = np.nan
        return
    e = eom_cable_scalars(y[0], y[2], y[3], y[4], y[6], y[7], X0d, X0dd, Fem, f1, f2, M,
                          p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G], p[P.S],
                          p[P.LN], d1, d2, p[P.ND], p[P.CS])
    x0, x2, x3 = solve_sym3(e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7], e[8])
    qdd[0], qdd[1], qdd[2], qdd[3] = x0, 0.0, x2, x3


@njit(cache=True, error_model="numpy")
def _qdd_none(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd):
    """:func:`_qdd_spring` without m2 (connection "none": l2'' = phi2'' = 0)."""
    if not regular(y, p):
        qdd[:] = np.nan
        return
    e = eom_none_scalars(y[0], y[2], y[4], y[6], X0d, X0dd, Fem, f1, f2, M, p[P.M1],
                         p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G], p[P.S], p[P.LN], d1, d2,
                         p[P.ND], p[P.CS])
    x0, x2 = solve_sym2(e[0], e[1], e[2], e[3], e[4])
    qdd[0], qdd[1], qdd[2], qdd[3] = x0, 0.0, x2, 0.0


@njit(cache=True, error_model="numpy")
def _qdd_any(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd):
    """The q'' function of ``p``'s connection (the general functions' choice, at run time);
    the connection variants (:func:`reference_functions`) are handed theirs."""
    conn = int(p[P.CONNECTION])
    if conn == 0:
        _qdd_spring(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd)
    elif conn == 1:
        _qdd_cable(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd)
    else:
        _qdd_none(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd)


def connection_qdd(conn, y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd):
    """Compiled code only: q'' into qdd (4,) by the equations of ``conn``, a connection
    code known when numba compiles the caller (a literal: ``CONN_SPRING``, or ``CONN_ANY``
    for ``p``'s connection chosen at run time). numba types the call for that code alone, so
    the other connections' equations are not compiled into the spring link's variants
    (branch pruning works on None arguments only)."""
    raise NotImplementedError("connection_qdd runs in compiled code only")


def connection_energy(conn, y, X0, X0d, p, mode, M):
    """Compiled code only: the energy function of ``conn`` (as :func:`connection_qdd`)."""
    raise NotImplementedError("connection_energy runs in compiled code only")


def _connection_function(conn, table: dict):
    """The function ``table`` holds for the literal connection code ``conn`` (None while
    numba has not yet made ``conn`` a literal: it retries with one, ``literally`` in the
    callers)."""
    if not isinstance(conn, types.IntegerLiteral):
        return None
    return table[conn.literal_value]


@overload(connection_qdd, prefer_literal=True)
def _ol_connection_qdd(conn, y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd):
    f = _connection_function(conn, {CONN_SPRING: _qdd_spring, CONN_ANY: _qdd_any})
    if f is None:
        return None

    def impl(conn, y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd):
        f(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd)
    return impl


@overload(connection_energy, prefer_literal=True)
def _ol_connection_energy(conn, y, X0, X0d, p, mode, M):
    f = _connection_function(conn, {CONN_SPRING: _energy_spring, CONN_ANY: _energy_any})
    if f is None:
        return None

    def impl(conn, y, X0, X0d, p, mode, M):
        return f(y, X0, X0d, p, mode, M)
    return impl


@njit(cache=True, error_model="numpy")
def _rhs_analysis_arrays(t, y, p, dydt):
    """:func:`rhs_analysis` of the reduced connections: the pivoted LU on arrays."""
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



@njit(cache=True, error_model="numpy", inline="always")
def _spring_rates(dydt, n, l1d, l2d, phi1d, phi2d, a00, a01, a03, a11, a12, a22, a23, a33,
                  b0, b1, b2, b3):
    """dy/dt (n components) of the spring link from the rates, its mass matrix (the generated
    scalars, structural zeros put back) and right-hand side: ``linalg.lu_solve4``, the array
    form's pivots and operations, so the same bits. Takes the rates as scalars: the callers
    read y and p once at their top, so numba's reference counting of those arrays pairs up
    within one block and is pruned (it was a quarter of the integrator's time)."""
    x0, x1, x2, x3 = lu_solve4(a00, a01, 0.0, a03, a01, a11, a12, 0.0, 0.0, a12, a22, a23,
                               a03, 0.0, a23, a33, b0, b1, b2, b3)
    if np.isnan(x0) and np.isnan(x3):  # a zero pivot: all NaN, as the array form
        for i in range(8):
            dydt[i] = np.nan
    else:
        dydt[0], dydt[1], dydt[2], dydt[3] = l1d, l2d, phi1d, phi2d
        dydt[4], dydt[5], dydt[6], dydt[7] = x0, x1, x2, x3
    for i in range(8, n):
        dydt[i] = 0.0


@njit(cache=True, error_model="numpy")
def _rhs_analysis_spring(t, y, p, dydt):
    """:func:`rhs_analysis` of the spring link without arrays: the scalar generated equations
    and ``linalg.lu_solve4``, the same operations as the array form (the full matrix with its
    structural zeros, the same pivots), so the same numbers to the last bit."""
    X0, X0d, X0dd = excitation(t, p)
    Fem, _ = solenoid(t, taut_yM(y, X0, p), p)
    f1, f2, _, _ = friction_coefficients(y, X0d, p)
    M = p[P.M]
    d1, d2 = (0.0, 0.0) if M == 0.0 else (p[P.D1], p[P.D2])  # as _eom
    (a00, a01, _, a03, a11, a12, _, a22, a23, a33,
     b0, b1, b2, b3) = eom_spring_scalars(
        y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0d, X0dd, Fem, f1, f2, M,
        p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G], p[P.S], p[P.LN], d1, d2,
        p[P.ND], p[P.CS])
    _spring_rates(dydt, y.size, y[4], y[5], y[6], y[7], a00, a01, a03, a11, a12, a22, a23, a33,
                  b0, b1, b2, b3)


# _nrt=False: numba's reference counting of dydt around the generated equations' call (an
# atomic increment and decrement per call) was 10 % of this function; nothing here allocates,
# and an allocation anywhere below would not compile without the runtime
@njit(cache=True, error_model="numpy", _nrt=False)
def rhs_analysis_sine_tanh(t, y, p, mode, dydt):
    """:func:`rhs_analysis` of one scenario class compiled on its own: spring link, sine
    slider, coils off, tanh Coulomb + viscous friction, taut bilateral cable (the Fig. 8 / 9
    rig, every point of their sweeps). The same operations as the general function, bit for
    bit (``tests/test_kernel_speed.py``), without the branches on the excitation kind, the
    coils and the friction law, whose calls through the integrator's function pointer cost
    ~10 % (``benchmarks/kernel_cost.py``). :func:`analysis_rhs` picks it."""
    f0, w = p[P.EXC_PRM], p[P.EXC_PRM + 1]
    ph = w * t + p[P.EXC_PRM + 2]
    X0d = f0 * w * math.cos(ph)
    X0dd = -f0 * w * w * math.sin(ph)
    eps, mu1, mu2 = p[P.EPS], p[P.MU1], p[P.MU2]
    # y and p read here, in one block (see _spring_rates); the branch below only on scalars
    l1, l2, phi1, phi2, l1d, l2d, phi1d, phi2d = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]
    n = y.size
    M, m1, m2, l20, k, c, g = p[P.M], p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G]
    s, Ln, nd, cs, pd1, pd2 = p[P.S], p[P.LN], p[P.ND], p[P.CS], p[P.D1], p[P.D2]
    f1 = mu1 * math.tanh((cs * X0d + l1d) / eps)
    f2 = mu2 * math.tanh(l1d / eps)
    d1, d2 = (0.0, 0.0) if M == 0.0 else (pd1, pd2)  # as _eom
    (a00, a01, _, a03, a11, a12, _, a22, a23, a33,
     b0, b1, b2, b3) = eom_spring_scalars(
        l1, l2, phi1, phi2, l1d, l2d, phi1d, phi2d, X0d, X0dd, 0.0, f1, f2, M, m1, m2, l20,
        k, c, g, s, Ln, d1, d2, nd, cs)
    _spring_rates(dydt, n, l1d, l2d, phi1d, phi2d, a00, a01, a03, a11, a12, a22, a23, a33,
                  b0, b1, b2, b3)


def analysis_rhs(p: np.ndarray):
    """The compiled analysis-path right-hand side for the parameter vector ``p``: the
    specialised :func:`rhs_analysis_sine_tanh` where its scenario class holds, else the
    general :func:`rhs_analysis` (the same numbers either way)."""
    if (p[P.CONNECTION] == 0.0 and int(p[P.EXC_KIND]) == 1 and p[P.COILS_ON] == 0.0
            and p[P.FRICTION] == P.FRICTION_COULOMB_VISCOUS):
        return rhs_analysis_sine_tanh
    return rhs_analysis


def plain_class(p: np.ndarray) -> bool:
    """True for the scenario class of the plain variants (:func:`rhs_plain`): the spring
    link, a taut bilateral cable, no coils, no friction or the tanh law (any excitation: every
    Fig. 8 - 11 reference run but the slack-cable, LuGre and stick-slip ones, the engine
    comparison's runs without coils)."""
    return bool(p[P.CONNECTION] == CONN_SPRING and p[P.CABLE_UNILATERAL] == 0.0
                and p[P.LINK_UNILATERAL] == 0.0 and p[P.COILS_ON] == 0.0
                and p[P.FRICTION] in (P.FRICTION_NONE, P.FRICTION_COULOMB_VISCOUS))


def reference_functions(p: np.ndarray) -> tuple:
    """(rhs, events, jump, diagnostics) compiled for the parameter vector ``p``: for the
    plain class (:func:`plain_class`) its variants (:func:`rhs_plain`, :func:`events_plain`,
    :func:`jump_bilateral`, :func:`diagnostics_plain`), for the other spring-linked runs with a
    smooth friction law the spring variants (:func:`rhs_spring`, :func:`events_spring`,
    :func:`jump_bilateral` / :func:`jump_smooth`, :func:`diagnostics_spring`); on the analysis
    path (``p[ANALYSIS_PATH]`` set) :func:`analysis_rhs` and :func:`events_analysis` for any
    connection. The same numbers, and numba compiles neither the stick-slip law nor the other
    connections' equations for them (nor, for the plain variants, the slack cable, the
    solenoid and the LuGre law). The cable and no-m2 connections, the exact stick-slip law and
    the m1-m2 rope get the general functions, which the install's warm-up compiles anyway (a
    variant per connection would add its compile time to every fresh cache). Chosen in
    Python, before the integrator is called: the integrator takes its functions as values, so
    a run compiles only the ones it is handed."""
    jump_f = jump_bilateral if p[P.CABLE_UNILATERAL] == 0.0 else jump_smooth
    if p[P.FRICTION] == P.FRICTION_STICK_SLIP or p[P.LINK_UNILATERAL] == 1.0:
        return rhs, events, jump, diagnostics
    plain = plain_class(p)
    if p[P.ANALYSIS_PATH] == 1.0:
        if plain:
            diagnostics_f = diagnostics_plain
        else:
            diagnostics_f = diagnostics_spring if p[P.CONNECTION] == CONN_SPRING else diagnostics
        return analysis_rhs(p), events_analysis, jump_f, diagnostics_f
    if p[P.CONNECTION] != CONN_SPRING:
        return rhs, events, jump, diagnostics
    if plain:
        return rhs_plain, events_plain, jump_bilateral, diagnostics_plain
    return rhs_spring, events_spring, jump_f, diagnostics_spring


@njit(cache=True, error_model="numpy")
def slider_position(t, p):
    """X0(t) (m) alone: what the bound events need, without the rates' trigonometry."""
    if int(p[P.EXC_KIND]) == 1:
        return p[P.EXC_PRM] * math.sin(p[P.EXC_PRM + 1] * t + p[P.EXC_PRM + 2])
    X0, _, _ = excitation(t, p)
    return X0


@njit(cache=True, error_model="numpy", inline="always")
def _sine_upper_gap(t, l1, top, f0, w, th):
    """:func:`upper_bound_gap` of the sine slider X0 = f0 sin(w t + th), from scalars
    (``top`` = Ln - s)."""
    margin = top - abs(f0) - l1
    if margin > 0.0:
        return margin
    return top - f0 * math.sin(w * t + th) - l1


@njit(cache=True, error_model="numpy", inline="always")
def upper_bound_gap(t, y, p):
    """The taut upper-bound event's value (m): Ln - s - X0 - l1, or, for the sine slider
    while l1 stays more than its amplitude f0 below Ln - s, the smaller positive
    Ln - s - f0 - l1. Same sign and same zero either way (|X0| <= f0), so the event fires at
    the same time; the bound is far in every sweep, and the sine was half of what the events
    cost per step (~50 of ~95 ns)."""
    if int(p[P.EXC_KIND]) == 1:
        return _sine_upper_gap(t, y[0], p[P.LN] - p[P.S], p[P.EXC_PRM], p[P.EXC_PRM + 1],
                               p[P.EXC_PRM + 2])
    return p[P.LN] - p[P.S] - slider_position(t, p) - y[0]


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
    if p[P.CONNECTION] == 0.0:
        _rhs_analysis_spring(t, y, p, dydt)
    else:
        _rhs_analysis_arrays(t, y, p, dydt)


@njit(cache=True, error_model="numpy")
def _smooth_taut(t, y, p, qdd, extras, conn):
    """q'' of the taut rig with a smooth friction law into qdd (4,) by the equations of
    ``conn`` (a compile-time connection code, :func:`connection_qdd`); returns (X0'',
    F_em). ``extras`` as :func:`_accelerations`."""
    literally(conn)  # before typing: numba compiles this function per connection code
    X0, X0d, X0dd = excitation(t, p)
    Fem, _ = _coil_force(t, taut_yM(y, X0, p), p, extras)
    f1, f2, _, _ = _friction(y, X0d, p, extras)
    connection_qdd(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M], p[P.D1], p[P.D2], qdd)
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
    regular there, so the event at l1 = l1_min is located normally."""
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



# Exact stick-slip friction (P.FRICTION_STICK_SLIP): the law's modes, switch functions and
# switches are compiled in models/friction/stick_slip.py; these adaptors place its switch
# functions into the kernel's event slots.


@njit(cache=True, error_model="numpy")
def _ss_events(t, y, p, mode, g):
    """Events 4, 5 of the stick-slip model (and the tension event 2)."""
    g[EV_CABLE], g[EV_PULLEY1], g[EV_PULLEY2] = ss_event_values(t, y, p, mode)


@njit(cache=True, error_model="numpy")
def _ss_jump(t, y, p, mode, k):
    return ss_switch(t, y, p, mode, 1 if k == EV_PULLEY1 else 2)

@njit(cache=True, error_model="numpy")
def accelerations(t, y, p, mode):
    """q'' (4,), cable tension at M T0 (N), friction jump T_R (N), F_em (N), f1, f2.

    In SLACK mode the cable carries nothing: T0 = T_R = 0 and m1, m2 move as if M = 0.
    """
    return _accelerations(t, y, p, mode, 1, 1, CONN_ANY)


@njit(cache=True, error_model="numpy")
def _accelerations(t, y, p, mode, general, extras, conn):
    """:func:`accelerations`; ``general`` None: the smooth friction laws only, no m1-m2 rope
    (the spring-link variants, :func:`rhs_spring`); ``extras`` None as well: the plain
    variants (:func:`plain_class`: a taut bilateral cable, no coils, no friction or the tanh
    law). The branches they never take (the exact stick-slip law, the rope; the slack cable,
    the solenoid, the LuGre law) are pruned when numba compiles it (a branch on an argument
    ``is None`` goes before typing). ``conn``: the compile-time connection code
    (:func:`connection_qdd`)."""
    literally(conn)
    if general is not None:  # the m1-m2 rope runs on the general functions only
        if mode & LINK_SLACK:
            return _link_slack_accelerations(t, y, p, mode)
    X0, X0d, X0dd = excitation(t, p)
    qdd = np.zeros(4)
    if extras is not None:
        if mode & SLACK:
            yM = y[int(p[P.IDX_YM])]
            Fem, _ = solenoid(t, yM, p)
            connection_qdd(conn, y, X0d, X0dd, 0.0, 0.0, 0.0, p, 0.0, 0.0, 0.0, qdd)
            return qdd, 0.0, 0.0, Fem, 0.0, 0.0
    if general is not None:
        if p[P.FRICTION] == P.FRICTION_STICK_SLIP:
            out = ss_state(t, y, p, mode)
            return out[0], out[1], out[2], out[3], out[4], out[5]
    Fem, _ = _coil_force(t, taut_yM(y, X0, p), p, extras)
    f1, f2, _, _ = _friction(y, X0d, p, extras)
    connection_qdd(conn, y, X0d, X0dd, Fem, f1, f2, p, p[P.M], p[P.D1], p[P.D2], qdd)
    M, g = p[P.M], p[P.G]
    T0 = M * (g + X0dd + qdd[0]) - Fem
    T0n = T0 if p[P.ND] == 1.0 else M * g - Fem
    P1, Q1, P2, Q2 = pulley_tensions(y[2], y[4], X0d, f1, f2, p[P.D1], p[P.D2], p[P.CS])
    T_R = (P2 - 1.0) * T0n + Q2
    return qdd, T0, T_R, Fem, f1, f2


@njit(cache=True, error_model="numpy")
def rhs(t, y, p, mode, dydt):
    """dy/dt of the rig in ``mode`` (the state layout of the module docstring)."""
    _rhs(t, y, p, mode, dydt, 1, 1, CONN_ANY)


@njit(cache=True, error_model="numpy")
def rhs_spring(t, y, p, mode, dydt):
    """:func:`rhs` of a spring-linked run with a smooth friction law off the analysis path:
    the exact stick-slip law and the analysis path are left out when numba compiles it (a
    branch on an argument ``is None`` is pruned before typing), and so are the other
    connections' equations (only :func:`_qdd_spring` is handed in), so a run compiles none
    of them. :func:`reference_functions` picks it."""
    _rhs(t, y, p, mode, dydt, None, 1, CONN_SPRING)


@njit(cache=True, error_model="numpy")
def rhs_plain(t, y, p, mode, dydt):
    """:func:`rhs_spring` of the plain class (:func:`plain_class`: a taut bilateral cable, no
    coils, no friction or the tanh law): without the slack cable, the solenoid and the LuGre
    law as well, the variant a fresh clone's first run compiles."""
    _rhs(t, y, p, mode, dydt, None, None, CONN_SPRING)


@njit(cache=True, error_model="numpy")
def _rhs(t, y, p, mode, dydt, general, extras, conn):
    literally(conn)
    if general is not None:
        if p[P.ANALYSIS_PATH] == 1.0:
            rhs_analysis(t, y, p, mode, dydt)
            return
    if extras is None:  # the plain variants: taut, a smooth law, the hot path alone
        _smooth_taut(t, y, p, dydt[4:8], extras, conn)
    elif mode & SLACK or mode & LINK_SLACK or p[P.FRICTION] == P.FRICTION_STICK_SLIP:
        qdd, T0, T_R, Fem, f1, f2 = _accelerations(t, y, p, mode, general, extras, conn)
        for i in range(4):
            dydt[4 + i] = qdd[i]
    else:
        # the hot path of every analysis: no tensions, no temporary arrays of its own
        X0dd, Fem = _smooth_taut(t, y, p, dydt[4:8], extras, conn)
    for i in range(4):
        dydt[i] = y[4 + i]
    n = y.size
    for i in range(8, n):
        dydt[i] = 0.0
    if extras is None:
        return
    if mode & SLACK:
        iy = int(p[P.IDX_YM])
        dydt[iy] = y[iy + 1]
        dydt[iy + 1] = p[P.G] - Fem / p[P.M]
    if p[P.FRICTION] == P.FRICTION_LUGRE:
        X0, X0d, X0dd = excitation(t, p)
        iz = int(p[P.IDX_Z])
        v1, v2 = cable_speeds(y, X0d, p)
        if mode & SLACK:
            v1 = 0.0
            v2 = 0.0
        dydt[iz] = lugre_zdot(y[iz], v1, p[P.MU1], p)
        dydt[iz + 1] = lugre_zdot(y[iz + 1], v2, p[P.MU2], p)


@njit(cache=True, error_model="numpy", inline="always")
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
    _events(t, y, p, mode, g, 1, 1, CONN_ANY)


@njit(cache=True, error_model="numpy")
def events_spring(t, y, p, mode, g):
    """:func:`events` without the exact stick-slip law's switches and the other connections
    (as :func:`rhs_spring`)."""
    _events(t, y, p, mode, g, None, 1, CONN_SPRING)


@njit(cache=True, error_model="numpy")
def events_plain(t, y, p, mode, g):
    """:func:`events` of the plain class (as :func:`rhs_plain`)."""
    _events(t, y, p, mode, g, None, None, CONN_SPRING)


# _nrt=False as rhs_analysis_sine_tanh: its reference counts were 24 of 42 ns per step
@njit(cache=True, error_model="numpy", _nrt=False)
def events_analysis(t, y, p, mode, g):
    """:func:`events` on the analysis path (``p[ANALYSIS_PATH] = 1``: smooth friction,
    bilateral cable, no m1-m2 rope, so the mode stays 0 and only the l1 bounds and the
    section can fire): the values :func:`events_spring` writes there. y and p are read once
    at the top and the section's sum is written out (:func:`section_value`'s operations), so
    numba's atomic reference counts of the arrays pair up in one block and are pruned (they
    were most of this function's cost)."""
    l1 = y[0]
    l1_min, top, sine = p[P.L1_MIN], p[P.LN] - p[P.S], int(p[P.EXC_KIND]) == 1
    f0, w, th = p[P.EXC_PRM], p[P.EXC_PRM + 1], p[P.EXC_PRM + 2]
    on = p[P.SECTION_ON] == 1.0
    n = P.SECTION_NORMAL
    acc = -p[P.SECTION_OFFSET]
    acc += p[n] * y[0]
    acc += p[n + 1] * y[1]
    acc += p[n + 2] * y[2]
    acc += p[n + 3] * y[3]
    acc += p[n + 4] * y[4]
    acc += p[n + 5] * y[5]
    acc += p[n + 6] * y[6]
    acc += p[n + 7] * y[7]
    if sine:
        gap = _sine_upper_gap(t, l1, top, f0, w, th)
    else:
        gap = top - slider_position(t, p) - l1
    g[0] = l1 - l1_min
    g[1] = gap
    g[2] = 1.0
    g[3] = acc if on else 1.0
    g[4] = 1.0
    g[5] = 1.0
    g[EV_LINK] = 1.0


@njit(cache=True, error_model="numpy")
def _events(t, y, p, mode, g, general, extras, conn):
    """:func:`events`; ``general``, ``extras`` and ``conn`` as :func:`_accelerations`."""
    g[0] = y[0] - p[P.L1_MIN]
    if mode & SLACK:
        yM = y[int(p[P.IDX_YM])]
        g[1] = yM  # M reaches its pulley
        # slack path length deficit: becomes zero (decreasing) when the cable re-tensions
        g[2] = p[P.LN] - (yM + p[P.S] + slider_position(t, p) + y[0])
    else:
        g[1] = upper_bound_gap(t, y, p)
        if p[P.FRICTION] == P.FRICTION_STICK_SLIP:
            if general is not None:
                _ss_events(t, y, p, mode, g)
        elif mode & LINK_SLACK:
            if general is not None:
                g[2] = _accelerations(t, y, p, mode, general, extras, CONN_ANY)[1]  # T0
        elif p[P.ANALYSIS_PATH] == 1.0 and p[P.CABLE_UNILATERAL] == 0.0:
            # a bilateral cable's tension sign change is only recorded (jump keeps the motion);
            # the analyses do not record it, and its solve was most of the events' cost
            g[2] = 1.0
        else:
            qdd = np.empty(4)
            X0dd, Fem = _smooth_taut(t, y, p, qdd, extras, conn)
            g[2] = p[P.M] * (p[P.G] + X0dd + qdd[0]) - Fem  # T0, as in accelerations
    if p[P.FRICTION] != P.FRICTION_STICK_SLIP or mode & SLACK:
        g[4] = 1.0
        g[5] = 1.0
    g[3] = section_value(y, p)
    if general is not None:
        g[EV_LINK] = link_event_value(t, y, p, mode)
    else:
        g[EV_LINK] = 1.0  # the smooth variants never run the rope (reference_functions)


@njit(cache=True, error_model="numpy")
def retension(t, y, p):
    """Inelastic jerk that makes the cable inextensible again (m1-m2 link taut): y changed in
    place.

    Generalized velocities (q', yM') jump by -A^-1 G^T J so that the cable's rate
    yM' + X0' + l1' = 0 afterwards; A is block-diag(A_slack(q), M), the impulse J0 on M and
    P J0 on m1 with the pulleys' impulsive friction ratio P (``models/jerk.py``).
    """
    jerk(t, y, p, True, False, JERK_CABLE, np.empty(N_JERK))


@njit(cache=True, error_model="numpy")
def jump(t, y, p, mode, k):
    return _jump(t, y, p, mode, k, 1, 1)


@njit(cache=True, error_model="numpy")
def jump_smooth(t, y, p, mode, k):
    """:func:`jump` without the exact stick-slip law's switches (as :func:`rhs_spring`)."""
    return _jump(t, y, p, mode, k, None, 1)


@njit(cache=True, error_model="numpy")
def jump_bilateral(t, y, p, mode, k):
    """:func:`jump_smooth` of a bilateral cable: no slack / re-tension jumps (their solve is
    never compiled for it)."""
    return _jump(t, y, p, mode, k, None, None)


@njit(cache=True, error_model="numpy")
def _jump(t, y, p, mode, k, general, unilateral):
    if k == EV_L1_LOWER:
        return -STATUS_L1_LOWER
    if k == EV_L1_UPPER:
        return -STATUS_L1_UPPER
    if k == EV_CABLE:
        if p[P.CABLE_UNILATERAL] == 0.0:
            return mode  # bilateral: a negative tension is only recorded
        if unilateral is None:  # pruned at compile time: a bilateral variant
            return mode
        X0, X0d, X0dd = excitation(t, p)
        iy = int(p[P.IDX_YM])
        if mode & SLACK:
            jerk(t, y, p, True, (mode & LINK_SLACK) != 0, JERK_CABLE, np.empty(N_JERK))
            y[iy] = 0.0
            y[iy + 1] = 0.0
            return mode & ~SLACK
        y[iy] = taut_yM(y, X0, p)
        y[iy + 1] = -X0d - y[4]
        return mode | SLACK
    if (k == EV_PULLEY1 or k == EV_PULLEY2) and p[P.FRICTION] == P.FRICTION_STICK_SLIP:
        if general is not None:
            return _ss_jump(t, y, p, mode, k)
    if k == EV_LINK and p[P.LINK_UNILATERAL] == 1.0:
        if general is None:  # pruned: the smooth variants never run the rope
            return mode
        if mode & LINK_SLACK:
            mode = _link_jerk(t, y, p, mode)
            y[1] = 0.0  # the rope is straight again: the rigid link's l2 = l2' = 0
            y[5] = 0.0
            taut = mode & ~LINK_SLACK
            qdd, _, _, _, _, _ = _accelerations(t, y, p, taut, general, 1, CONN_ANY)
            if link_tension(t, y, p, taut, qdd) < 0.0:
                return mode  # the rope would have to push: m2 leaves again at once
            return taut
        return mode | LINK_SLACK  # l2 = l2' = 0 at the switch: m2 leaves continuously
    return mode


@njit(cache=True, error_model="numpy")
def jacobian(t, y, p, J):
    """d f / d y (8 x 8) of the taut rig with smooth friction, from the generated derivatives:
    one LU of the mass matrix serves the accelerations and all columns."""
    _jacobian_and_qdd(t, y, p, J, np.empty(4))


@njit(cache=True, error_model="numpy")
def _jacobian_and_qdd(t, y, p, J, qdd_out):
    """:func:`jacobian` into J, and q'' of the active coordinates into qdd_out (4,): the
    solve the Jacobian needs anyway is the analysis path's right-hand side (the same matrix,
    the same pivoted LU), so the tangent equations need not solve a second time."""
    if p[P.CONNECTION] == 0.0:
        _jacobian_spring(t, y, p, J, qdd_out)
    else:
        _jacobian_arrays(t, y, p, J, qdd_out)


@njit(cache=True, error_model="numpy")
def _spring_columns(t, y, p):
    """The spring link's Jacobian in scalars: (ok, LU rows, pivots, q'' (4 scalars), the
    right-hand sides of the eight acceleration columns, column after column). The mass matrix
    and its factors as ``linalg.lu_factor4`` (the array LU's operations), the column sums as
    the generated ``jac_spring_columns`` (those of :func:`_jacobian_arrays`): the same bits,
    and no temporary array. ``ok`` False: A is singular (q'' and the columns are NaN)."""
    X0, X0d, X0dd = excitation(t, p)
    Fem, dF_dyM = solenoid(t, taut_yM(y, X0, p), p)
    f1, f2, df1, df2 = friction_coefficients(y, X0d, p)
    M = p[P.M]
    d1, d2 = (0.0, 0.0) if M == 0.0 else (p[P.D1], p[P.D2])  # as _eom
    (a00, a01, _, a03, a11, a12, _, a22, a23, a33,
     b0, b1, b2, b3) = eom_spring_scalars(
        y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0d, X0dd, Fem, f1, f2, M,
        p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G], p[P.S], p[P.LN], d1, d2,
        p[P.ND], p[P.CS])
    ok, rows, piv = lu_factor4(a00, a01, 0.0, a03, a01, a11, a12, 0.0, 0.0, a12, a22, a23,
                               a03, 0.0, a23, a33)
    q0 = q1 = q2 = q3 = np.nan
    if ok:
        q0, q1, q2, q3 = lu_solve4_factored(rows, piv, b0, b1, b2, b3)
    # the derivatives with the p[D1], p[D2] of _jac (not the M = 0 zeros of the solve above)
    c = jac_spring_columns(
        y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0d, X0dd, Fem, f1, f2, M,
        p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G], p[P.S], p[P.LN], p[P.D1],
        p[P.D2], p[P.ND], p[P.CS], q0, q1, q2, q3, df1, df2, dF_dyM)
    return ok, rows, piv, q0, q1, q2, q3, c


@njit(cache=True, error_model="numpy")
def _jacobian_spring(t, y, p, J, qdd_out):
    """:func:`_jacobian_arrays` of the spring link from :func:`_spring_columns` and the
    eight column solves (the same bits)."""
    ok, rows, piv, q0, q1, q2, q3, c = _spring_columns(t, y, p)
    for i in range(8):
        for j in range(8):
            J[i, j] = 0.0
    if not ok:  # a singular A: NaN, as in rhs_analysis
        for i in range(8):
            for j in range(8):
                J[i, j] = np.nan
        for j in range(4):
            qdd_out[j] = np.nan
        return
    qdd_out[0], qdd_out[1], qdd_out[2], qdd_out[3] = q0, q1, q2, q3
    for j in range(4):
        J[j, 4 + j] = 1.0
    # column m: A^-1 c[:, m] (c holds the columns one after another)
    for m in range(8):
        x0, x1, x2, x3 = lu_solve4_factored(rows, piv, c[4 * m], c[4 * m + 1],
                                            c[4 * m + 2], c[4 * m + 3])
        J[4, m], J[5, m], J[6, m], J[7, m] = x0, x1, x2, x3


@njit(cache=True, error_model="numpy")
def _tangent_spring(t, Y, p, dYdt):
    """:func:`rhs_tangent` of the spring link on the analysis path without the Jacobian as an
    array: each column's solve goes straight into the products J Phi, which add up in the
    order of :func:`rhs_tangent`'s loop (j = 0..7, zeros and ones of the coordinate rows
    included), so the same bits with no temporary array per call."""
    k = (Y.size - 9) // 8
    ok, rows, piv, q0, q1, q2, q3, c = _spring_columns(t, Y[:8], p)
    if not ok:  # a zero pivot: J is NaN, so is every rate (as rhs_tangent)
        for i in range(Y.size):
            dYdt[i] = np.nan
        return
    dYdt[0], dYdt[1], dYdt[2], dYdt[3] = Y[4], Y[5], Y[6], Y[7]
    dYdt[4], dYdt[5], dYdt[6], dYdt[7] = q0, q1, q2, q3
    for i in range(4):  # the rows of the coordinates: J[i, j] = 1 for j = 4 + i, else 0
        for v in range(k):
            acc = 0.0
            for j in range(8):
                acc += (1.0 if j == 4 + i else 0.0) * Y[8 + j * k + v]
            dYdt[8 + i * k + v] = acc
    for i in range(4 * k):
        dYdt[8 + 4 * k + i] = 0.0
    d4 = d5 = d6 = d7 = 0.0
    for m in range(8):
        x0, x1, x2, x3 = lu_solve4_factored(rows, piv, c[4 * m], c[4 * m + 1],
                                            c[4 * m + 2], c[4 * m + 3])
        for v in range(k):
            w = Y[8 + m * k + v]
            dYdt[8 + 4 * k + v] += x0 * w
            dYdt[8 + 5 * k + v] += x1 * w
            dYdt[8 + 6 * k + v] += x2 * w
            dYdt[8 + 7 * k + v] += x3 * w
        if m == 4:
            d4 = x0
        elif m == 5:
            d5 = x1
        elif m == 6:
            d6 = x2
        elif m == 7:
            d7 = x3
    tr = 0.0
    for _ in range(4):
        tr += 0.0  # J[i, i] of the coordinate rows, as rhs_tangent adds them
    tr += d4
    tr += d5
    tr += d6
    tr += d7
    dYdt[Y.size - 1] = tr


@njit(cache=True, error_model="numpy")
def _jacobian_arrays(t, y, p, J, qdd_out):
    """The Jacobian and q'' on arrays: the reduced connections (and the reference the scalar
    spring form is tested against)."""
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
        for j in range(4):
            qdd_out[j] = np.nan
        return
    qdd = b.copy()
    lu_solve_inplace(A, n, piv, qdd)
    for j in range(n):
        qdd_out[j] = qdd[j]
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


def tangent_rhs(p: np.ndarray):
    """The compiled tangent equations for the parameter vector ``p``: :func:`rhs_tangent_spring`
    for the spring link on the analysis path (the continuation's monodromy runs), else the
    general :func:`rhs_tangent` (the same numbers either way). Chosen in Python, as
    :func:`reference_functions`."""
    if p[P.ANALYSIS_PATH] == 1.0 and p[P.CONNECTION] == CONN_SPRING:
        return rhs_tangent_spring
    return rhs_tangent


@njit(cache=True, error_model="numpy")
def rhs_tangent_spring(t, Y, p, mode, dYdt):
    """:func:`rhs_tangent` of the spring link on the analysis path, compiled alone: without
    the other connections' Jacobians and the general path, which the general function
    compiles (most of a first continuation's compile time, ``benchmarks/compile_profile.py
    --cli``)."""
    _tangent_spring(t, Y, p, dYdt)


@njit(cache=True, error_model="numpy")
def rhs_tangent(t, Y, p, mode, dYdt):
    """The state (8), ``k`` tangent vectors (8 x k, row-major: ``Phi' = J Phi``) and one last
    component whose rate is tr J: its increase over an interval is the exact integral of the
    phase-space contraction rate, so the sum of the exponents can be checked against it
    (Liouville) to integration accuracy. Taut rig, smooth friction (as :func:`jacobian`)."""
    if p[P.ANALYSIS_PATH] == 1.0 and p[P.CONNECTION] == 0.0:
        _tangent_spring(t, Y, p, dYdt)  # the same numbers without the arrays below
        return
    k = (Y.size - 9) // 8
    J = np.empty((8, 8))
    if p[P.ANALYSIS_PATH] == 1.0:
        # the Jacobian's LU is rhs_analysis's: its q'' are the state's rates, bit for bit
        conn = int(p[P.CONNECTION])
        qdd = np.empty(4)
        _jacobian_and_qdd(t, Y[:8], p, J, qdd)
        for i in range(8):
            dYdt[i] = 0.0
        if np.isnan(J[0, 0]):  # a zero pivot, as rhs_analysis
            for i in range(8):
                dYdt[i] = np.nan
        else:
            for j in range(N_ACTIVE[conn]):
                q = ACTIVE_TABLE[conn, j]
                dYdt[q] = Y[4 + q]
                dYdt[4 + q] = qdd[j]
    else:
        _rhs(t, Y[:8], p, mode, dYdt[:8], None, 1, CONN_ANY)  # tangents need a smooth law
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
    return _energy(t, y, p, mode, CONN_ANY)


@njit(cache=True, error_model="numpy")
def _energy(t, y, p, mode, conn):
    """:func:`energy` with the energy function of ``conn``, a compile-time connection code
    (:func:`connection_energy`)."""
    literally(conn)
    X0, X0d, X0dd = excitation(t, p)
    M = 0.0 if mode & SLACK else p[P.M]
    E = connection_energy(conn, y, X0, X0d, p, mode, M)
    if mode & SLACK:
        iy = int(p[P.IDX_YM])
        E += 0.5 * p[P.M] * y[iy + 1] ** 2 - p[P.M] * p[P.G] * y[iy]
    return E


@njit(cache=True, error_model="numpy")
def _energy_spring(y, X0, X0d, p, mode, M):
    """T + U (J) of m1, m2 and M (mass M (kg): 0 while the cable is slack) of the spring
    link (the general generated energy; the rope's slack m2 as k = c = 0)."""
    k, c = (0.0, 0.0) if mode & LINK_SLACK else (p[P.K], p[P.C])
    return energy_spring(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0, X0d, M,
                         p[P.M1], p[P.M2], p[P.L20], k, c, p[P.G], p[P.S], p[P.LN],
                         p[P.D1], p[P.D2], p[P.ND], p[P.CS])


@njit(cache=True, error_model="numpy")
def _energy_cable(y, X0, X0d, p, mode, M):
    """:func:`_energy_spring` of the cable connection's taut rod."""
    return energy_cable(y[0], y[2], y[3], y[4], y[6], y[7], X0, X0d, M, p[P.M1], p[P.M2],
                        p[P.L20], p[P.K], p[P.C], p[P.G], p[P.S], p[P.LN], p[P.D1],
                        p[P.D2], p[P.ND], p[P.CS])


@njit(cache=True, error_model="numpy")
def _energy_none(y, X0, X0d, p, mode, M):
    """:func:`_energy_spring` without m2."""
    return energy_none(y[0], y[2], y[4], y[6], X0, X0d, M, p[P.M1], p[P.M2], p[P.L20],
                       p[P.K], p[P.C], p[P.G], p[P.S], p[P.LN], p[P.D1], p[P.D2], p[P.ND],
                       p[P.CS])


@njit(cache=True, error_model="numpy")
def _energy_any(y, X0, X0d, p, mode, M):
    """The energy function of ``p``'s connection, chosen at run time; the m1-m2 rope while
    slack: m2 free at the distance l20 + l2, no link energy."""
    if mode & LINK_SLACK:
        return _energy_spring(y, X0, X0d, p, mode, M)
    conn = int(p[P.CONNECTION])
    if conn == 0:
        return _energy_spring(y, X0, X0d, p, mode, M)
    if conn == 1:
        return _energy_cable(y, X0, X0d, p, mode, M)
    return _energy_none(y, X0, X0d, p, mode, M)


@njit(cache=True, error_model="numpy")
def diagnostics(ts, ys, modes, p, out):
    """Per output sample: [X0, X0', X0'', T0, T_R, F_em, energy, l1'', l2'', phi1'', phi2'',
    yM, yM', power_friction, power_damping, power_em] into out[n, 16]."""
    _diagnostics(ts, ys, modes, p, out, 1, 1, CONN_ANY)


@njit(cache=True, error_model="numpy")
def diagnostics_spring(ts, ys, modes, p, out):
    """:func:`diagnostics` of a smooth friction law and the spring link (as
    :func:`rhs_spring`)."""
    _diagnostics(ts, ys, modes, p, out, None, 1, CONN_SPRING)


@njit(cache=True, error_model="numpy")
def diagnostics_plain(ts, ys, modes, p, out):
    """:func:`diagnostics` of the plain class (as :func:`rhs_plain`)."""
    _diagnostics(ts, ys, modes, p, out, None, None, CONN_SPRING)


@njit(cache=True, error_model="numpy")
def _diagnostics(ts, ys, modes, p, out, general, extras, conn):
    literally(conn)
    for i in range(ts.size):
        t = ts[i]
        y = ys[i]
        mode = modes[i]
        X0, X0d, X0dd = excitation(t, p)
        qdd, T0, T_R, Fem, f1, f2 = _accelerations(t, y, p, mode, general, extras, conn)
        out[i, 0], out[i, 1], out[i, 2] = X0, X0d, X0dd
        out[i, 3], out[i, 4], out[i, 5] = T0, T_R, Fem
        out[i, 6] = _energy(t, y, p, mode, conn)
        for j in range(4):
            out[i, 7 + j] = qdd[j]
        if mode & SLACK:
            iy = int(p[P.IDX_YM])
            out[i, 11], out[i, 12] = y[iy], y[iy + 1]
        else:
            out[i, 11] = taut_yM(y, X0, p)
            out[i, 12] = -X0d - y[4]
        # dissipated power (W) of the pulleys: (T1 - T0) v1 + (T2 - T1) v2 at the cable's true
        # sliding speeds v1 = X0' + l1', v2 = l1'. The law's speeds differ from them only by
        # the X0' that cable_speed "paper" (cs = 0) leaves out of the law at O1.
        v1, v2 = cable_speeds(y, X0d, p)
        if mode & STICK1:  # a stuck bearing's law speed is zero (up to round-off)
            v1 = 0.0
        if mode & STICK2:
            v2 = 0.0
        v1 += (1.0 - p[P.CS]) * X0d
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
    if p[P.FRICTION] == P.FRICTION_NONE:
        return 0.0
    y = np.zeros(8)
    y[2] = phi1
    y[4] = l1d
    f1, f2, _, _ = friction_coefficients(y, X0d, p)
    return tension_jump(phi1, l1d, X0d, f1, f2, T0n, p)


# The m1-m2 rope of connection "cable" (rig.link = "unilateral", p[LINK_UNILATERAL] = 1): taut it
# is the rigid link of the cable connection, slack (mode LINK_SLACK) m2 is free. Event EV_LINK:
# the rope's tension falls through 0 (taut -> slack), l2 rises through 0, i.e. the distance
# m1-m2 reaches l20 (slack -> taut, an inelastic jerk: models/jerk.py).


@njit(cache=True, error_model="numpy")
def _link_slack_qdd(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2, qdd):
    """q'' (4,) into qdd with the m1-m2 rope slack (:func:`rig_terms.slack_link_scalars`); NaN
    where the mass matrix is singular (l1 = 0 or m2 at m1)."""
    if y[0] == 0.0 or not np.isfinite(y[0]) or p[P.L20] + y[1] == 0.0:
        qdd[:] = np.nan
        return
    e = slack_link_scalars(y, X0d, X0dd, Fem, f1, f2, p, M, d1, d2)
    x0, x1, x2, x3 = solve_sym4(e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7], e[8],
                                e[9], e[10], e[11], e[12], e[13])
    qdd[0], qdd[1], qdd[2], qdd[3] = x0, x1, x2, x3


@njit(cache=True, error_model="numpy")
def _link_slack_accelerations(t, y, p, mode):
    """:func:`accelerations` with the m1-m2 rope slack (smooth friction laws)."""
    X0, X0d, X0dd = excitation(t, p)
    qdd = np.zeros(4)
    if mode & SLACK:
        Fem, _ = solenoid(t, y[int(p[P.IDX_YM])], p)
        _link_slack_qdd(y, X0d, X0dd, 0.0, 0.0, 0.0, p, 0.0, 0.0, 0.0, qdd)
        return qdd, 0.0, 0.0, Fem, 0.0, 0.0
    Fem, _ = solenoid(t, taut_yM(y, X0, p), p)
    f1, f2, _, _ = friction_coefficients(y, X0d, p)
    _link_slack_qdd(y, X0d, X0dd, Fem, f1, f2, p, p[P.M], p[P.D1], p[P.D2], qdd)
    M, g = p[P.M], p[P.G]
    T0 = M * (g + X0dd + qdd[0]) - Fem
    T0n = T0 if p[P.ND] == 1.0 else M * g - Fem
    T_R = tension_jump(y[2], y[4], X0d, f1, f2, T0n, p)
    return qdd, T0, T_R, Fem, f1, f2


@njit(cache=True, error_model="numpy")
def _link_jerk(t, y, p, mode):
    """The rope's re-tension jerk on y; returns the mode after it. A unilateral main cable that
    the jerk would have to push (J0 < 0: the rope jerks m1 up) goes slack instead, and the jerk
    moves m1 and m2 alone."""
    main_slack = (mode & SLACK) != 0
    if main_slack or p[P.CABLE_UNILATERAL] == 0.0:
        jerk(t, y, p, main_slack, True, JERK_LINK, np.empty(N_JERK))
        return mode
    trial = y.copy()
    out = np.empty(N_JERK)
    jerk(t, trial, p, False, True, JERK_LINK, out)
    if out[JERK_J0] >= 0.0:
        y[:] = trial
        return mode
    X0, X0d, X0dd = excitation(t, p)
    iy = int(p[P.IDX_YM])
    y[iy] = taut_yM(y, X0, p)
    y[iy + 1] = -X0d - y[4]
    jerk(t, y, p, True, True, JERK_LINK, out)
    return mode | SLACK


@njit(cache=True, error_model="numpy")
def link_tension(t, y, p, mode, qdd):
    """Tension (N) of the taut m1-m2 link of connection "cable", given the accelerations qdd
    (4,) of that mode: the constraint force the rigid link carries, from the l2 row of the
    spring connection's equations at l2 = l2' = 0 (A[1] q'' - b[1] = -T: a tension pulls l2
    shorter). 0 while the rope is slack."""
    if mode & LINK_SLACK:
        return 0.0
    X0, X0d, X0dd = excitation(t, p)
    # the l2 row holds no M, no F_em and no friction (they act on l1 only)
    e = slack_link_scalars(y, X0d, X0dd, 0.0, 0.0, 0.0, p, 0.0, 0.0, 0.0)
    return e[11] - (e[1] * qdd[0] + e[4] * qdd[1] + e[5] * qdd[2] + e[6] * qdd[3])


@njit(cache=True, error_model="numpy")
def link_event_value(t, y, p, mode):
    """Event EV_LINK: the taut rope's tension (N), or -l2 (m) while it is slack; 1.0 (never
    zero) for the spring link, no link or the bilateral rod."""
    if p[P.LINK_UNILATERAL] != 1.0:
        return 1.0
    if mode & LINK_SLACK:
        return -y[1]
    qdd, _, _, _, _, _ = accelerations(t, y, p, mode)
    return link_tension(t, y, p, mode, qdd)


@njit(cache=True, error_model="numpy")
def link_tensions(ts, ys, modes, p, out):
    """The m1-m2 link's tension (N) per output sample into out (n,): the rigid link's
    constraint force for connection "cable" (0 while its rope is slack), k l2 + c l2' for the
    spring link, 0 without m2."""
    conn = int(p[P.CONNECTION])
    for i in range(ts.size):
        y = ys[i]
        if conn == 0:
            out[i] = p[P.K] * y[1] + p[P.C] * y[5]
        elif conn == 1:
            qdd, _, _, _, _, _ = accelerations(ts[i], y, p, modes[i])
            out[i] = link_tension(ts[i], y, p, modes[i], qdd)
        else:
            out[i] = 0.0
