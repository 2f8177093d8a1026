"""The forcing period of a scenario, without the compiled kernel: the sweep's parent process
checks every swept value with it before any worker starts, and importing the integrator
(numba) there cost about 0.9 s of a ``pendulab sweep``."""

from __future__ import annotations

import math

from pendulab.errors import ScenarioError

__all__ = ["forcing_period"]


def forcing_period(scenario) -> float:
    """Forcing period T = 2 pi / omega (s) of the scenario's excitation."""
    omega = float(scenario.excitation.omega)
    if omega <= 0.0:
        raise ScenarioError(f"scenario key 'excitation.omega' = {omega}: needs omega > 0 for a "
                            "stroboscopic map")
    return 2.0 * math.pi / omega
