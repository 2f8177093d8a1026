"""A fifth engine as a third party writes one: the reference equations (``pendulab.models.rhs``)
integrated by scipy's DOP853, the world state from the geometry's forward map.

The contract test installs this module with a ``toy_engine-0.0.dist-info`` whose
``entry_points.txt`` registers it under ``pendulab.backends`` as ``toy``; nothing in pendulab
names it. It models a taut bilateral cable and the spring link only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy
from scipy.integrate import solve_ivp

from pendulab import models
from pendulab.backend import EngineBackend, EngineRun, Option, Progress, positive
from pendulab.models import geometry
from pendulab.models.actuators.excitation import excitation_from_scenario
from pendulab.scenario import Scenario


class ToyBackend(EngineBackend):
    """scipy DOP853 on the reference right-hand side; taut bilateral cable, spring link."""

    name = "toy"
    capabilities = frozenset({
        "bilateral_cable", "connection_spring", "sine", "solenoid", "switching",
        "coulomb_viscous", "quasi_static_normal_tension", "dynamic_normal_tension",
    })
    OPTIONS = {"rtol": Option(float, 1e-10, positive, "relative and absolute tolerance (-)")}
    ACCURATE_OPTIONS = {"rtol": 1e-10}
    TIMESTEP_OPTION = None  # adaptive: no timestep to refine

    def engine_version(self) -> str:
        return f"scipy {scipy.__version__}"

    def _run(self, scenario: Scenario, opts: dict[str, Any], times: np.ndarray,
             y0: np.ndarray, progress: Progress) -> EngineRun:
        tol = opts["rtol"]
        sol = solve_ivp(lambda t, y: models.rhs(scenario, t, y), (times[0], times[-1]), y0,
                        method="DOP853", t_eval=times, rtol=tol, atol=tol)
        progress(float(sol.t[-1]) if sol.t.size else float(times[0]))
        t, y = sol.t, sol.y.T
        r = scenario.rig
        exc = excitation_from_scenario(scenario)
        X0, X0_dot = exc.position(t), exc.velocity(t)
        pos = geometry.positions(y[:, :4].T, X0, r.s, r.Ln, r.l20)
        vel = geometry.velocities(y[:, :4].T, y[:, 4:].T, X0_dot, r.l20)
        world = geometry.WorldState(X0, X0_dot, pos.xM, pos.yM, vel["vyM"], pos.x1, pos.y1,
                                    vel["vx1"], vel["vy1"], pos.x2, pos.y2, vel["vx2"],
                                    vel["vy2"])
        forces = [models.tensions(scenario, tk, yk) for tk, yk in zip(t, y)]
        tension = np.array([f["T0"] for f in forces])
        return EngineRun(
            t, world, tension, np.array([f["T_R"] for f in forces]),
            np.array([f["F_em"] for f in forces]), tension < 0.0,
            "completed" if sol.status == 0 else f"failed: {sol.message}")
