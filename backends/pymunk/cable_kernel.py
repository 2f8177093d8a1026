"""The cable M -> O1 -> O2 -> m1 as compiled code: Chipmunk's pre-solve callback and the step loop.

The penalty cable's tension T = max(0, kc (L - Ln) + cc L') with the pulley friction jump T_R
and the solenoid force F_em of the shared compiled actuator kernels
(:mod:`pendulab.models.kernel`), set as body forces in the groove joint's pre-solve (see
:mod:`.scene` for why there). :func:`_pre_solve` is a numba ``cfunc`` Chipmunk calls directly;
:func:`advance` runs the steps of one output interval with ``cpSpaceStep`` called from compiled
code and the slider's excitation from the shared kernel; :func:`sample_row` evaluates the logged
quantities at a sample. No Python runs between two samples.

Data: the space's ``userData`` points at the int64 array ``links`` (addresses of the float64
cable state ``state``, of the actuator parameters ``p`` and its length, and of the bodies M and
m1, indices ``LINK_*``); ``state`` holds the driver's inputs, the element's constants and its
outputs (indices below). The owner (:class:`.scene.CableOverPulleys`) keeps both alive.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import carray, cfunc, njit, types

from pendulab.backends.raw_memory import doubles_at, words_at
from pendulab.models import kernel as K

from .chipmunk_raw import (
    BODY_FORCE,
    BODY_POSITION,
    BODY_VELOCITY,
    BODY_WORDS,
    SPACE_USER_DATA,
    space_step,
)

STOP_NONE = 0
STOP_L1_LOWER = 1
STOP_L1_UPPER = 2

# state: inputs set by the driver before every step (values at the step's end)
T_END = 0  # t (s)
X0 = 1  # slider position (m)
X0_DOT = 2  # slider velocity (m/s)
# outputs of the latest pre-solve (stop and slack_seen and peak_tension: since the driver
# reset them)
STOP = 3  # STOP_* code
SLACK_SEEN = 4  # 1.0 once the cable went slack
TENSION = 5  # T (N)
FRICTION = 6  # T_R (N)
PEAK_TENSION = 7  # largest T (N)
EX = 8  # cable direction O2 -> m1, x and y (the latest one that was set)
EY = 9
# constants
S = 10  # rig.s (m)
LN = 11  # rig.Ln (m)
KC = 12  # penalty stiffness (N/m)
CC = 13  # penalty damping (N s/m)
FRICTION_ON = 14  # 1.0 / 0.0
COILS_ON = 15
QUASI_STATIC = 16  # normal tension M g - F_em (1.0) or the cable's own (0.0)
MG = 17  # M g (N)
N_STATE = 18

LINK_STATE = 0
LINK_P = 1
LINK_P_SIZE = 2
LINK_M = 3
LINK_M1 = 4
N_LINKS = 5

#: logged per sample, in this order (:func:`sample_row`)
LOG = ("X0", "X0_dot", "yM", "vyM", "x1", "y1", "vx1", "vy1", "x2", "y2", "vx2", "vy2",
       "tension", "friction", "F_em", "xM")
LOG_TENSION = LOG.index("tension")


@njit(cache=True, error_model="numpy")
def _raw_tension(state, yM, vyM, l1, l1d, X0n, X0dn):
    """Penalty tension before the tension-only cut (N): kc stretch + cc stretch rate."""
    stretch = yM + state[S] + X0n + l1 - state[LN]
    return state[KC] * stretch + state[CC] * (vyM + X0dn + l1d)


@njit(cache=True, error_model="numpy")
def _friction_jump(state, p, t, dx, y1, l1d, X0dn, T, F_em):
    """T_R (N) of the shared pulley law, normal tension M g - F_em or T."""
    T0 = state[MG] - F_em if state[QUASI_STATIC] != 0.0 else T
    return K.friction_jump(math.atan2(dx, y1), l1d, X0dn, T0, p)


@njit(cache=True, error_model="numpy")
def _solenoid(state, p, t, yM):
    return K.solenoid(t, yM, p)[0] if state[COILS_ON] != 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def cable_forces(state, p, Mb, m1b):
    """Set the cable's forces on M and m1 (struct words ``Mb``, ``m1b``) for this step from
    their new positions and the velocities before the step (which only the damping uses)."""
    t = state[T_END]
    X0n = state[X0]
    X0dn = state[X0_DOT]
    yM = Mb[BODY_POSITION + 1]
    vyM = Mb[BODY_VELOCITY + 1]
    x1 = m1b[BODY_POSITION]
    y1 = m1b[BODY_POSITION + 1]
    vx1 = m1b[BODY_VELOCITY]
    vy1 = m1b[BODY_VELOCITY + 1]
    dx = x1 - X0n
    l1 = math.hypot(dx, y1)
    if l1 <= 0.0:
        state[STOP] = STOP_L1_LOWER
        return
    if l1 >= state[LN] - state[S] - X0n:
        state[STOP] = STOP_L1_UPPER
    ex = dx / l1
    ey = y1 / l1
    if ex * state[EX] + ey * state[EY] < 0.0:
        # the cable direction flipped within one step: m1 went through the moving pulley
        # (l1 = |r1 - O2| itself never reaches zero in discrete time)
        state[STOP] = STOP_L1_LOWER
        return
    state[EX] = ex
    state[EY] = ey
    l1d = ex * (vx1 - X0dn) + ey * vy1
    T = _raw_tension(state, yM, vyM, l1, l1d, X0n, X0dn)
    F_em = _solenoid(state, p, t, yM)
    if T <= 0.0:
        # tension-only: a slack cable neither pulls nor carries bearing friction
        T = 0.0
        T_R = 0.0
        state[SLACK_SEEN] = 1.0
    else:
        if T > state[PEAK_TENSION]:
            # an unstable penalty cable (h too large for kc) bounces slack-taut with tension
            # kicks far above the rig's weight: the driver calls that divergence
            state[PEAK_TENSION] = T
        T_R = _friction_jump(state, p, t, dx, y1, l1d, X0dn, T, F_em) \
            if state[FRICTION_ON] != 0.0 else 0.0
    T2 = T + T_R
    if T2 < 0.0:
        T2 = 0.0
    state[TENSION] = T
    state[FRICTION] = T_R
    # Y down: the cable and the solenoid (F_em > 0 upward) pull M towards -Y. Chipmunk zeroes
    # body forces after each step and nothing else applies any: set them (world frame, at the
    # centre of mass)
    Mb[BODY_FORCE] = 0.0
    Mb[BODY_FORCE + 1] = -T - F_em
    m1b[BODY_FORCE] = -T2 * ex
    m1b[BODY_FORCE + 1] = -T2 * ey


def _pre_solve(constraint, space):
    """Chipmunk's ``cpConstraintPreSolveFunc`` of the groove joint: the cable forces."""
    links = carray(words_at(carray(words_at(space), SPACE_USER_DATA + 1)[SPACE_USER_DATA]),
                   N_LINKS)
    state = carray(doubles_at(links[LINK_STATE]), N_STATE)
    p = carray(doubles_at(links[LINK_P]), links[LINK_P_SIZE])
    Mb = carray(doubles_at(links[LINK_M]), BODY_WORDS)
    m1b = carray(doubles_at(links[LINK_M1]), BODY_WORDS)
    cable_forces(state, p, Mb, m1b)


@functools.cache
def _compiled_pre_solve():
    # the CFunc object owns the machine code: cached here, it lives as long as the process
    return cfunc(types.void(types.voidptr, types.voidptr), cache=True,
                 error_model="numpy")(_pre_solve)


def pre_solve_address() -> int:
    """Address of the compiled :func:`_pre_solve` (compiled, or loaded from numba's cache, on
    the first call rather than at import: importing the backend stays cheap)."""
    return _compiled_pre_solve().address


@njit(cache=True, error_model="numpy")
def advance(step_fn, space, state, p, ta, tb, n, h):
    """Step the space at address ``space`` from ``ta`` to ``tb`` (s) in ``n`` steps of ``h``
    (s); returns the number of steps taken (fewer when the cable element stopped the run).
    ``state[X0]``, ``state[X0_DOT]`` hold the slider at the last step's end afterwards."""
    for i in range(n):
        # the step end times from the interval start (not accumulated: no drift over 1e6
        # steps), the last one exactly tb
        t1 = ta + h * (i + 1) if i < n - 1 else tb
        # the cable element takes X0(t1) and X0'(t1) of the step's end from the shared
        # excitation kernel, so the pulley O2 it pulls over is exactly the shared excitation's
        X0n, X0dn, _ = K.excitation(t1, p)
        state[T_END] = t1
        state[X0] = X0n
        state[X0_DOT] = X0dn
        space_step(step_fn, space, h)
        if state[STOP] != STOP_NONE:
            return i + 1
    return n


@njit(cache=True, error_model="numpy")
def sample_row(state, p, M_addr, m1_addr, m2_addr, t, X0n, X0dn, row, bound):
    """The logged quantities :data:`LOG` at an output time (the end of a step) into ``row``;
    m2's entries NaN when ``m2_addr`` is 0. The cable forces are those the element would set
    in this state, evaluated with this state's velocities (the callback itself sees the
    velocities before its step). Returns False when a value (m2's NaNs aside) is not finite
    or not below ``bound`` in magnitude (m, m/s, N: the run diverged)."""
    Mb = carray(doubles_at(M_addr), BODY_WORDS)
    m1b = carray(doubles_at(m1_addr), BODY_WORDS)
    xM = Mb[BODY_POSITION]
    yM = Mb[BODY_POSITION + 1]
    vyM = Mb[BODY_VELOCITY + 1]
    x1 = m1b[BODY_POSITION]
    y1 = m1b[BODY_POSITION + 1]
    vx1 = m1b[BODY_VELOCITY]
    vy1 = m1b[BODY_VELOCITY + 1]
    if m2_addr != 0:
        m2b = carray(doubles_at(m2_addr), BODY_WORDS)
        x2 = m2b[BODY_POSITION]
        y2 = m2b[BODY_POSITION + 1]
        vx2 = m2b[BODY_VELOCITY]
        vy2 = m2b[BODY_VELOCITY + 1]
    else:
        x2 = y2 = vx2 = vy2 = np.nan
    dx = x1 - X0n
    l1 = math.hypot(dx, y1)
    if l1 > 0:
        ex = dx / l1
        ey = y1 / l1
    else:
        ex = 0.0
        ey = 1.0
    l1d = ex * (vx1 - X0dn) + ey * vy1
    T = _raw_tension(state, yM, vyM, l1, l1d, X0n, X0dn)
    F_em = _solenoid(state, p, t, yM)
    T_R = 0.0
    if T <= 0.0:
        T = 0.0
    elif state[FRICTION_ON] != 0.0:
        T_R = _friction_jump(state, p, t, dx, y1, l1d, X0dn, T, F_em)
    values = (X0n, X0dn, yM, vyM, x1, y1, vx1, vy1, x2, y2, vx2, vy2, T, T_R, F_em, xM)
    ok = True
    for j in range(len(values)):
        v = values[j]
        row[j] = v
        if not (abs(v) < bound) and not (m2_addr == 0 and 8 <= j <= 11):
            ok = False
    return ok
