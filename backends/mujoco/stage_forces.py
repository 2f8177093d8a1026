"""pendulab's forces on the MuJoCo rig at one RK4 stage, compiled: the solenoid force on M and
the pulley friction jump on m1, from the shared kernels, written into ``qfrc_applied``.

One compiled call per stage replaces a dozen Python-level reads, writes and two kernel
dispatches (benchmarks/engines_speed.py on ``engine_agreement:friction_solenoid``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pendulab.models import kernel as K

#: layout of ``idx`` (int64): qpos / dof addresses of the joints the forces read and load
Q_M, V_M, Q_S, V_S, Q_X1, V_X1, Q_Z1, V_Z1 = range(8)
#: layout of ``geo`` (float64): initial body positions (m, world), M (kg), g (m/s^2), flags
ZM0, XS0, X10, Z10, MASS_M, GRAVITY, SOLENOID_ON, FRICTION_ON, QUASI_STATIC = range(9)


@njit(cache=True, error_model="numpy")
def stage_forces(t: float, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray,
                 qfrc: np.ndarray, idx: np.ndarray, geo: np.ndarray, p: np.ndarray,
                 out: np.ndarray) -> None:
    """Set the solenoid force on M's joint and the friction pull on m1's joints (N) in
    ``qfrc`` at time ``t`` (s); ``out`` = [F_em (N, upward), T_R (N)].

    The normal tension is M g - F_em (quasi-static) or M (z_M'' + g) - F_em with z_M'' of
    the previous RK4 stage (``qacc``: a lag of half a step).
    """
    X0 = geo[XS0] + qpos[idx[Q_S]]
    X0d = qvel[idx[V_S]]
    yM = -(geo[ZM0] + qpos[idx[Q_M]])
    F = K.solenoid(t, yM, p)[0] if geo[SOLENOID_ON] != 0.0 else 0.0
    qfrc[idx[V_M]] = F  # upward on M = world +z
    T_R = 0.0
    if geo[FRICTION_ON] != 0.0:
        dx = geo[X10] + qpos[idx[Q_X1]] - X0
        dy = -(geo[Z10] + qpos[idx[Q_Z1]])  # model Y of m1 below the slider line
        l1 = math.hypot(dx, dy)
        vx = qvel[idx[V_X1]] - X0d
        vy = -qvel[idx[V_Z1]]
        l1d = (dx * vx + dy * vy) / l1
        phi1 = math.atan2(dx, dy)
        if geo[QUASI_STATIC] != 0.0:
            T0 = geo[MASS_M] * geo[GRAVITY] - F
        else:
            T0 = geo[MASS_M] * (qacc[idx[V_M]] + geo[GRAVITY]) - F
        T_R = K.friction_jump(phi1, l1d, X0d, T0, p)
        # T_R more tension on m1's side: a pull on m1 towards O2 along the cable
        qfrc[idx[V_X1]] = -T_R * dx / l1
        qfrc[idx[V_Z1]] = T_R * dy / l1
    out[0] = F
    out[1] = T_R
