"""The actuators of one scenario as fast scalar callables, for engines' force callbacks.

Every backend calls these same compiled kernels (:mod:`pendulab.models.kernel`), so the crank
drive, the solenoid pair and the pulley friction are literally the same on every engine:

    act = ActuatorSet.from_scenario(sc)
    X0, X0_dot, X0_ddot = act.excitation(t)
    F_em = act.solenoid_force(t, yM)                   # N, upward on M
    T_R = act.friction_jump(phi1, l1_dot, X0_dot, T0)  # N, tension jump m1 side minus M side
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pendulab.models import kernel as K
from pendulab.models import parameters as P


@dataclass(frozen=True)
class ActuatorSet:
    p: np.ndarray
    normal_tension: str
    M: float
    g: float

    @classmethod
    def from_scenario(cls, scenario) -> ActuatorSet:
        pk = P.pack(scenario)
        return cls(pk.p, scenario.friction.normal_tension, scenario.rig.M, scenario.rig.g)

    def excitation(self, t: float) -> tuple[float, float, float]:
        """(X0, X0', X0'') in m, m/s, m/s^2."""
        return K.excitation(float(t), self.p)

    def solenoid_force(self, t: float, yM: float) -> float:
        """Solenoid force on M (N, positive upward) at M's position yM (m, Y down)."""
        return K.solenoid(float(t), float(yM), self.p)[0]

    def friction_jump(self, phi1: float, l1_dot: float, X0_dot: float, T0: float) -> float:
        """T_R = T2 - T0 (N) of the pulley law with normal tension T0 (N).

        For ``normal_tension = "quasi_static"`` pass T0 = M g - F_em; for "dynamic" the engine's
        own cable tension at M.
        """
        return K.friction_jump(float(phi1), float(l1_dot), float(X0_dot), float(T0), self.p)

    def quasi_static_tension(self, t: float, yM: float) -> float:
        """M g - F_em (N): the normal tension of the quasi-static friction variant."""
        return self.M * self.g - self.solenoid_force(t, yM)
