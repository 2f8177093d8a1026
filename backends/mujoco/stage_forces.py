"""pendulab's forces on the MuJoCo rig at one RK4 stage, compiled: the solenoid force on M and
the pulley friction jump on m1, from the shared kernels, written into ``qfrc_applied``.

Everything the forces need besides the state lives in the run's ``mjData.userdata`` (layout
below, written by :func:`fill_userdata`), so that one block serves both callers: the native
callback (:mod:`.native_control`, called by MuJoCo from C at every stage) and, in crank mode,
the Python callback, which passes views of the same block.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pendulab.models import kernel as K

#: layout of ``idx`` (stored as float64): qpos / dof addresses of the joints the forces read
#: and load
Q_M, V_M, Q_S, V_S, Q_X1, V_X1, Q_Z1, V_Z1 = range(8)
N_IDX = 8
#: layout of ``geo`` (float64): initial body positions (m, world), M (kg), g (m/s^2), flags
ZM0, XS0, X10, Z10, MASS_M, GRAVITY, SOLENOID_ON, FRICTION_ON, QUASI_STATIC = range(9)
N_GEO = 9
#: ``out``: [F_em (N, upward), T_R (N)] of the last stage
N_OUT = 2
#: ``userdata``: [size, nq, nv, idx (N_IDX), geo (N_GEO), out (N_OUT), p (the kernels'
#: parameter vector)]
U_SIZE, U_NQ, U_NV = range(3)
U_IDX = 3
U_GEO = U_IDX + N_IDX
U_OUT = U_GEO + N_GEO
U_P = U_OUT + N_OUT


def userdata_size(p: np.ndarray) -> int:
    """Length of the ``userdata`` block for the parameter vector ``p``."""
    return U_P + int(np.asarray(p).size)


def fill_userdata(ud: np.ndarray, nq: int, nv: int, idx: np.ndarray, geo: np.ndarray,
                  p: np.ndarray) -> None:
    """Write the layout above into ``ud`` (the model's ``nuserdata`` = :func:`userdata_size`).

    ``mj_resetData`` zeroes ``userdata``: a reset run needs the block written again (the
    native callback applies no force to a block whose size entry does not match)."""
    if ud.size != userdata_size(p):
        raise ValueError(f"userdata holds {ud.size} values, the forces need "
                         f"{userdata_size(p)}")
    ud[U_SIZE], ud[U_NQ], ud[U_NV] = ud.size, nq, nv
    ud[U_IDX:U_GEO] = idx
    ud[U_GEO:U_OUT] = geo
    ud[U_OUT:U_P] = 0.0
    ud[U_P:] = p


@njit(cache=True, error_model="numpy")
def stage_forces(t: float, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray,
                 qfrc: np.ndarray, idx: np.ndarray, geo: np.ndarray, p: np.ndarray,
                 out: np.ndarray) -> None:
    """Set the solenoid force on M's joint and the friction pull on m1's joints (N) in
    ``qfrc`` at time ``t`` (s); ``out`` = [F_em (N, upward), T_R (N)].

    The normal tension is M g - F_em (quasi-static) or M (z_M'' + g) - F_em with z_M'' of
    the previous RK4 stage (``qacc``: a lag of half a step).
    """
    q_M, v_M, q_s, v_s = int(idx[Q_M]), int(idx[V_M]), int(idx[Q_S]), int(idx[V_S])
    X0 = geo[XS0] + qpos[q_s]
    X0d = qvel[v_s]
    yM = -(geo[ZM0] + qpos[q_M])
    F = K.solenoid(t, yM, p)[0] if geo[SOLENOID_ON] != 0.0 else 0.0
    qfrc[v_M] = F  # upward on M = world +z
    T_R = 0.0
    if geo[FRICTION_ON] != 0.0:
        q_x1, v_x1 = int(idx[Q_X1]), int(idx[V_X1])
        q_z1, v_z1 = int(idx[Q_Z1]), int(idx[V_Z1])
        dx = geo[X10] + qpos[q_x1] - X0
        dy = -(geo[Z10] + qpos[q_z1])  # model Y of m1 below the slider line
        l1 = math.hypot(dx, dy)
        vx = qvel[v_x1] - X0d
        vy = -qvel[v_z1]
        l1d = (dx * vx + dy * vy) / l1
        phi1 = math.atan2(dx, dy)
        if geo[QUASI_STATIC] != 0.0:
            T0 = geo[MASS_M] * geo[GRAVITY] - F
        else:
            T0 = geo[MASS_M] * (qacc[v_M] + geo[GRAVITY]) - F
        T_R = K.friction_jump(phi1, l1d, X0d, T0, p)
        # T_R more tension on m1's side: a pull on m1 towards O2 along the cable
        qfrc[v_x1] = -T_R * dx / l1
        qfrc[v_z1] = T_R * dy / l1
    out[0] = F
    out[1] = T_R
