"""Kinematic excitation of the moving pulley O2: X0(t), X0'(t), X0''(t) (m, m/s, m/s^2).

Every excitation object has ``position(t)``, ``velocity(t)``, ``acceleration(t)`` (vectorised
over ``t``) and ``kernel_params()``, the numbers the compiled reference kernel needs
(see :data:`KIND_NONE` ...). The crank drive lives in :mod:`.crank`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pendulab.models.actuators.excitation_kinds import KIND_CRANK_SERVO_SINE, KIND_NONE, KIND_SINE

__all__ = ["KIND_NONE", "KIND_SINE", "KIND_CRANK_SERVO_SINE", "NoExcitation", "SineSlider",
           "excitation_from_scenario"]


@dataclass(frozen=True)
class NoExcitation:
    """The slider stands still at X0 = 0."""

    def position(self, t):
        return np.zeros_like(np.asarray(t, dtype=float))

    velocity = position
    acceleration = position

    def state(self, t):
        z = self.position(t)
        return z, z, z

    def kernel_params(self) -> tuple[int, tuple[float, ...]]:
        return KIND_NONE, ()

    @classmethod
    def from_scenario(cls, scenario) -> NoExcitation:
        return cls()


@dataclass(frozen=True)
class SineSlider:
    """X0(t) = f0 sin(omega t + theta); f0 in m, omega in rad/s, theta in rad."""

    f0: float
    omega: float
    theta: float = 0.0

    def position(self, t):
        return self.f0 * np.sin(self.omega * np.asarray(t, dtype=float) + self.theta)

    def velocity(self, t):
        return self.f0 * self.omega * np.cos(self.omega * np.asarray(t, dtype=float) + self.theta)

    def acceleration(self, t):
        return -self.f0 * self.omega**2 * np.sin(self.omega * np.asarray(t, dtype=float)
                                                 + self.theta)

    def state(self, t):
        return self.position(t), self.velocity(t), self.acceleration(t)

    def kernel_params(self) -> tuple[int, tuple[float, ...]]:
        return KIND_SINE, (self.f0, self.omega, self.theta)

    @classmethod
    def from_scenario(cls, scenario) -> SineSlider:
        e = scenario.excitation
        return cls(e.f0, e.omega, e.theta)


def excitation_from_scenario(scenario):
    """The excitation object a scenario describes (sine, crank or none)."""
    kind = scenario.excitation.kind
    if kind == "none":
        return NoExcitation()
    if kind == "sine":
        return SineSlider.from_scenario(scenario)
    from pendulab.models.actuators.crank import CrankDrive

    return CrankDrive.from_scenario(scenario)
