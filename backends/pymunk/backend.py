"""The pymunk backend: the rig of :mod:`.scene` stepped with a fixed timestep.

Chipmunk (pymunk's engine) integrates with semi-implicit Euler (positions with the old
velocities, then velocities with forces at the new positions): first order in the timestep.
``richardson = true`` runs the scenario twice, at h and h/2 on the same output grid, and
reports 2 z(h/2) - z(h) for every logged quantity z (world positions and velocities, cable
tension, friction jump, solenoid force); the generalized coordinates, their rates and the
energy are then computed from the combined positions and velocities.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymunk

from pendulab.backend import ENGINE_CAPABILITIES, EngineBackend, EngineRun, Progress
from pendulab.models.geometry import WorldState
from pendulab.options import Option, non_negative, positive, within
from pendulab.scenario import Scenario

from .cable_kernel import LOG, LOG_TENSION, advance, sample_row
from .chipmunk_raw import address, space_step_address
from .scene import STOP_L1_LOWER, STOP_NONE, build_scene

#: a state component beyond this (m, m/s) counts as diverged
_DIVERGED = 1e6
#: a cable tension beyond this many times the rig's weight counts as diverged: an unstable
#: penalty cable (h too large for kc) does not always overflow, being tension-only it can
#: also bounce with metres of stretch while every number stays finite
_DIVERGED_TENSION = 1e3


@dataclass
class RawRun:
    """Samples of one fixed-step run at the output times it reached."""

    t: np.ndarray
    z: np.ndarray  # (n, len(LOG)): see cable_kernel.LOG
    slack: np.ndarray
    status: str
    n_steps: int
    wall: float


def run_fixed_step(scenario: Scenario, t_out: np.ndarray, y0: np.ndarray, h: float,
                   opts: dict[str, Any], substeps: int = 1,
                   progress: Progress | None = None) -> RawRun:
    """Step the space from t_out[0] over the output times with steps of about h (s).

    Each output interval is cut into n = ceil(interval / h) equal steps; ``substeps``
    multiplies n (the Richardson partner run uses 2, so its steps are exactly half). The
    steps of an interval run in compiled code (:func:`.cable_kernel.advance`); Python only
    sees the samples.
    """
    sc = build_scene(scenario, y0, float(t_out[0]), cable_stiffness=opts["cable_stiffness"],
                     cable_damping=opts["cable_damping"], iterations=opts["iterations"])
    slider, cable = sc.slider, sc.cable
    state, p = cable.state, cable.p
    space_addr = address(sc.space._space)
    step_fn = space_step_address()
    M_addr, m1_addr = address(sc.M._body), address(sc.m1._body)
    m2_addr = address(sc.m2._body) if sc.m2 is not None else 0
    # nothing in the space acts through the kinematic slider (the cable element takes X0 and
    # X0' as numbers): it stands still between samples and is placed at every sample, for
    # drawing and for the state a caller reads
    slider.velocity = (0.0, 0.0)
    n_out = t_out.size
    z = np.full((n_out, len(LOG)), np.nan)
    slack = np.zeros(n_out, dtype=bool)
    X0, X0d = sc.excitation(float(t_out[0]))
    sample_row(state, p, M_addr, m1_addr, m2_addr, float(t_out[0]), X0, X0d, z[0],
               _DIVERGED)
    slack[0] = z[0, LOG_TENSION] <= 0.0
    status = "completed"
    n_steps = 0
    k_done = 1
    r = scenario.rig
    T_max = _DIVERGED_TENSION * (r.M + r.m1 + (r.m2 if sc.m2 is not None else 0.0)) * r.g
    start = _time.perf_counter()
    for k in range(1, n_out):
        ta = float(t_out[k - 1])
        span = float(t_out[k]) - ta
        n = max(1, math.ceil(span / h - 1e-9)) * substeps
        hk = span / n
        cable.slack_seen = False
        cable.peak_tension = 0.0
        taken = advance(step_fn, space_addr, state, p, ta, float(t_out[k]), n, hk)
        n_steps += taken
        if cable.stop != STOP_NONE:
            status = "l1_lower_bound" if cable.stop == STOP_L1_LOWER else "l1_upper_bound"
            break
        X0, X0d = cable.X0, cable.X0_dot
        # the slider at the sample (it stands still between samples)
        slider.position = (X0, 0.0)
        row = z[k]
        finite = sample_row(state, p, M_addr, m1_addr, m2_addr, float(t_out[k]), X0, X0d, row,
                            _DIVERGED)
        if not finite or cable.peak_tension > T_max:
            row[:] = np.nan
            status = "diverged"
            break
        slack[k] = cable.slack_seen or row[LOG_TENSION] <= 0.0
        k_done = k + 1
        if progress is not None and progress(float(t_out[k])):
            status = "budget_exceeded"
            break
    wall = _time.perf_counter() - start
    return RawRun(t_out[:k_done], z[:k_done], slack[:k_done], status, n_steps, wall)


def _combine(coarse: RawRun, fine: RawRun) -> RawRun:
    """Richardson extrapolation 2 z(h/2) - z(h) on the samples both runs reached."""
    n = min(coarse.t.size, fine.t.size)
    z = 2.0 * fine.z[:n] - coarse.z[:n]
    status = fine.status if fine.status != "completed" else coarse.status
    # slack is a property of a run, not a quantity: either run going slack counts
    slack = coarse.slack[:n] | fine.slack[:n] | (z[:, LOG_TENSION] <= 0.0)
    # the tension of the combination can dip below zero only if one run was slack
    z[:, LOG_TENSION] = np.maximum(z[:, LOG_TENSION], 0.0)
    return RawRun(fine.t[:n], z, slack, status, coarse.n_steps + fine.n_steps,
                  coarse.wall + fine.wall)


class PymunkBackend(EngineBackend):
    """The rig in pymunk (Chipmunk 2-D), fixed-step semi-implicit Euler.

    Native in pymunk: dynamic bodies M, m1, m2 with gravity; M's vertical guide
    (``GrooveJoint``); the kinematic slider carrying O2; the m1-m2 link as ``DampedSpring``
    (connection "spring", Chipmunk's exponential damper) or as a tension-only ``SlideJoint``
    rope (connection "cable"); the integrator and constraint solver. Added by pendulab: the
    cable over the two pulleys (pymunk has no pulley joint and no user constraints), a
    tension-only penalty force element applied in a pre-solve callback at every step, which
    also carries the pulley-bearing friction jump and the solenoid force from the shared
    compiled actuator kernels; the crank drive enters through the slider's prescribed motion;
    optional Richardson extrapolation of two runs (h and h/2) for second-order accuracy.
    The engine cable is tension-only: bilateral scenarios run, and samples where the engine
    cable went slack are marked ``slack``. Not supported: stick-slip and LuGre friction.
    """

    name = "pymunk"
    capabilities = ENGINE_CAPABILITIES
    OPTIONS = {
        "timestep": Option(float, 1e-5, positive,
                           "fixed step h (s); steps shrink slightly to land on output times"),
        "cable_stiffness": Option(float, 1e8, within(1e3, 1e12),
                                  "penalty stiffness kc of the M-O1-O2-m1 cable (N/m); "
                                  "stable for h < about 2 / sqrt(kc (1/M + 1/m1))"),
        "cable_damping": Option(float, 2000.0, non_negative,
                                "penalty damping cc of the cable (N s/m)"),
        "richardson": Option(bool, False, None,
                             "two runs at h and h/2 combined as 2 z(h/2) - z(h) (2nd order)"),
        "iterations": Option(int, 10, positive,
                             "Chipmunk solver iterations (groove joint, rope link)"),
    }

    #: options meeting the issue's accuracy targets (errors in the module docstring of
    #: :mod:`pendulab.backends.pymunk`); used by benchmarks/engines_speed.py and validation
    ACCURATE_OPTIONS = {"timestep": 4e-5, "cable_stiffness": 1e8,
                        "cable_damping": 2000.0, "richardson": True}
    #: timesteps (s) of the refinement study, coarsest first (1.6e-4 s and above is unstable at
    #: the default cable stiffness)
    TIMESTEPS = (8e-5, 4e-5, 2e-5, 1e-5, 5e-6)

    def engine_version(self) -> str:
        return f"pymunk {pymunk.version}"

    def _run(self, scenario: Scenario, opts: dict[str, Any], times: np.ndarray,
             y0: np.ndarray, progress: Progress) -> EngineRun:
        h = opts["timestep"]
        if opts["richardson"]:
            # progress follows the finer (longer) second run only
            raw = _combine(run_fixed_step(scenario, times, y0, h, opts),
                           run_fixed_step(scenario, times, y0, h, opts, substeps=2,
                                          progress=progress))
        else:
            raw = run_fixed_step(scenario, times, y0, h, opts, progress=progress)
        z = raw.z
        col = {name: z[:, i] for i, name in enumerate(LOG)}
        m2 = ((col["x2"], col["y2"], col["vx2"], col["vy2"])
              if scenario.rig.connection != "none" else ())
        world = WorldState(col["X0"], col["X0_dot"], col["xM"], col["yM"], col["vyM"],
                           col["x1"], col["y1"], col["vx1"], col["vy1"], *m2)
        return EngineRun(
            raw.t, world, col["tension"], col["friction"], col["F_em"], raw.slack, raw.status,
            attrs={"timestep": h, "richardson": int(opts["richardson"]),
                   "cable_stiffness": opts["cable_stiffness"],
                   "cable_damping": opts["cable_damping"], "iterations": opts["iterations"],
                   "n_steps": raw.n_steps, "stepping_wall_time": raw.wall,
                   "engine_cable": "tension-only penalty force element (cannot push)",
                   "integrator": "semi-implicit Euler (Chipmunk), fixed step"})
