"""The pulley friction jump T_R as one compiled call from the Exudyn friction connector.

Exudyn evaluates the connector's user function at every Newton iteration (about four a step):
through :class:`~pendulab.models.actuators.shared.ActuatorSet` that is three compiled calls
and the node reads, 70 % of a one-period Fig. 9 run (``benchmarks/continuation_speed.py``).
Here the same kernels (excitation, solenoid, friction law) run inside one compiled function,
so the arithmetic is the shared kernel's.
"""

from __future__ import annotations

import math

from numba import njit

from pendulab.models import kernel as K


@njit(cache=True, error_model="numpy")
def pulley_friction(t, q, index, start, l1_dot, T_cable, quasi_static, M, g, p):
    """T_R (N, tension jump m1 side minus M side) at time t (s) from Exudyn's ODE2
    coordinates q: ``index`` holds the indices of m1's x and y, the slider's x and M's y in q,
    ``start`` their Exudyn-frame (y up) reference positions (m); l1' (m/s) and the normal
    tension: M g - F_em(t, yM) when ``quasi_static``, else ``T_cable`` (N), the engine's own."""
    x1 = start[0] + q[index[0]]
    y1 = -(start[1] + q[index[1]])  # model frame, Y down
    xS = start[2] + q[index[2]]
    yM = -(start[3] + q[index[3]])
    phi1 = math.atan2(x1 - xS, y1)
    X0_dot = K.excitation(t, p)[1]
    T0 = M * g - K.solenoid(t, yM, p)[0] if quasi_static else T_cable
    return K.friction_jump(phi1, l1_dot, X0_dot, T0, p)
