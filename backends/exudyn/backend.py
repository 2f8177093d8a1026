"""The Exudyn backend: the rig built from Exudyn items, solved by generalized-alpha.

What Exudyn represents natively: rigid bodies and mass points, the cable over a fixed and a
moving sheave (``ReevingSystemSprings``: one massless axial spring-damper along the whole path,
radii 0, friction-free), the m1-m2 spring-damper, the prescribed slider (a coordinate
constraint with time-dependent offset functions), the implicit generalized-alpha integrator
with Newton. What pendulab adds on top: the pulley-bearing friction (the tension jump T_R as a
user force between the slider and m1, from the shared compiled friction kernel), the solenoid
force (a user force on M's coordinate, shared kernel), the tension-only m1-m2 rope for
connection "cable" (a spring-damper user force), the slack flag (rope force <= 0), the state
mapping back to (l1, l2, phi1, phi2) and resampling onto the output times (cubic Hermite on
the steps' positions and velocities; the velocities are its derivative).

Cable slack: the reeving system is a linear axial spring-damper; with ``regularizationForce``
F_reg > 0 Exudyn saturates the compressive rope force smoothly at -F_reg (measured: linear in
tension, about -0.64 F_reg where the linear law gives -0.68 F_reg, -F_reg within 1e-5 N beyond
-1.5 F_reg). So a slack cable still pushes M and m1 away from their pulleys with F_reg, where
the unilateral reference carries exactly 0 and re-tensions with an inelastic jerk. On
``slack_cable`` run to 10.6 s (reference slack 9.97 ... 10.11 s) with the defaults (F_reg = 0.01
N, DA = 4e4 N s: about critical damping of the axial mode, which makes the re-tensioning
inelastic like the reference's jerk) the engine is slack over the same samples (one sample
differs) and the largest position error grows from 2.3e-5 m before the slack phase to 7.8e-5 m
after it (with F_reg = 0.1 N: 5.9e-4 m; with DA = 0 the rope bounces elastically and stays off
by 2e-3 m). Bilateral scenarios run on the same tension-only rope; ``slack`` marks rope force <=
0.

Friction with ``normal_tension = "dynamic"`` reads the rope force of the current Newton
iterate, so at convergence T0 is the engine's own tension of the same step (no lag).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import exudyn as exu
import numpy as np
from scipy.interpolate import CubicHermiteSpline

from pendulab.backend import ENGINE_CAPABILITIES, EngineBackend, EngineRun, Progress
from pendulab.models import geometry
from pendulab.models.actuators.shared import ActuatorSet
from pendulab.models.geometry import WorldState
from pendulab.options import Option, non_negative, positive, resolve_options, within
from pendulab.scenario import Scenario

from .model import build_rig

IMPLICIT_SOLVERS = {"generalized_alpha": "GeneralizedAlpha",
                    "trapezoidal_index2": "TrapezoidalIndex2"}
# Exudyn's explicit solvers ignore the coordinate constraint's offset user functions (measured
# with RK44: the slider stays at X0(0), no warning), so they are refused by name.
EXPLICIT_SOLVERS = ("rk44", "rk33", "rk67", "dopri5", "dverk6", "ode23", "explicit_euler",
                    "explicit_midpoint", "velocity_verlet")


#: residual reduction per Newton iteration (-) below which the Jacobian is kept
NEWTON_CONTRACTIVITY = 3e-3


def _solver_check(v: str) -> str | None:
    if v in IMPLICIT_SOLVERS:
        return None
    if v.lower() in EXPLICIT_SOLVERS:
        return ("explicit Exudyn solvers freeze the prescribed slider (they ignore the "
                "coordinate constraint's offset user functions: the slider stays at X0(0)); "
                "use one of " + ", ".join(IMPLICIT_SOLVERS))
    return "must be one of " + ", ".join(IMPLICIT_SOLVERS)


def _fraction(v: float) -> str | None:
    return None if 0.0 <= v <= 1.0 else "must be in [0, 1]"




def link_stiffness(scenario: Scenario, opts: dict[str, Any]) -> float:
    """Stiffness (N/m) of the tension-only m1-m2 rope: the option, else the rig's."""
    return float(opts.get("link_stiffness") or scenario.rig.link_cable_stiffness)


def simulation_settings(opts: dict[str, Any], t0: float, t1: float, stiff_rope: bool = False):
    """Fixed-step implicit settings, nothing written to files or the console; ``stiff_rope``:
    the rig has the tension-only m1-m2 rope (connection "cable")."""
    h = opts["timestep"]
    n = max(1, math.ceil((t1 - t0) / h - 1e-9))
    st = exu.SimulationSettings()
    ti = st.timeIntegration
    ti.startTime = t0
    ti.endTime = t1
    ti.numberOfSteps = n
    ti.verboseMode = 0
    ti.stepInformation = 0
    # a step that Newton cannot close is halved a few times, then the run counts as diverged
    ti.minimumStepSize = h * 1e-3
    # the Newton tolerances stay at Exudyn's defaults: 1e-12 made the run 250x less accurate
    # Modified Newton keeps its Jacobian until an iteration shrinks the residual by less than
    # this factor. At Exudyn's 0.5 the stiff cable's Jacobian (its direction turns with phi1)
    # goes stale and a step takes 6 iterations at a contraction of about 0.1; at 3e-3 a step
    # takes 3 with one Jacobian per 90 steps: 1.5x faster, positions within 3e-9 m. With the
    # stiff m1-m2 rope fresh Jacobians do not contract faster (5 iterations a step at 2
    # Jacobians a step, measured), so there Exudyn's default stays.
    ti.newton.modifiedNewtonContractivity = 0.5 if stiff_rope else NEWTON_CONTRACTIVITY
    ti.generalizedAlpha.spectralRadius = opts["spectral_radius"]
    ti.generalizedAlpha.computeInitialAccelerations = True
    st.solution.file.write = False
    st.solution.sensors.writePeriod = (t1 - t0) / n
    st.show.computationTime = False
    st.show.statistics = False
    st.show.globalTimers = False
    return st, n


@dataclass
class RawRun:
    """Sensor data at the step times (Exudyn frame) and how the run ended."""

    t: np.ndarray
    data: dict[str, np.ndarray]
    status: str
    message: str = ""
    t_final: float = float("nan")


def bound_before_divergence(inside: np.ndarray, finite: np.ndarray,
                            lower: np.ndarray) -> str | None:
    """The bound a diverged run's steps met before their first non-finite one, or None.

    The bounds are checked at output times only (``run_rig``): M can pass its pulley between
    two, and Newton then fails on the state past it, which is the bound's doing, not a
    divergence of the model. ``inside``/``finite``/``lower`` per stored step: within both
    bounds, all values finite, m1 at its pulley (l1 <= l1_min)."""
    bad = ~(inside & finite)
    if not bad.any():
        return None
    k = int(np.argmax(bad))
    if not finite[k] or inside[k]:
        return None
    return "l1_lower_bound" if lower[k] else "l1_upper_bound"


def run_rig(scenario: Scenario, y0: np.ndarray, t_out: np.ndarray,
            opts: dict[str, Any], progress: Any = None) -> tuple[RawRun, Any]:
    """Build and solve the rig from ``y0`` at t_out[0] to t_out[-1] (s); ``progress(t)``
    (the template's) is asked before every step whether the budget is spent."""
    act = ActuatorSet.from_scenario(scenario)
    t0, t1 = float(t_out[0]), float(t_out[-1])
    rig = build_rig(scenario, y0, t0, opts, act)
    mbs = rig.mbs
    Position = exu.OutputVariableType.Position
    bM, b1, bS = rig.objects["M"], rig.objects["m1"], rig.objects["slider"]
    stop: list[str] = []
    next_out = [min(1, t_out.size - 1)]
    l1_min = scenario.rig.l1_min

    def bounds(mbs_, t):
        # once per output interval, as the other engines: a Python call per step that only
        # compares two numbers costs nothing next to the step (benchmarks/engines_speed.py);
        # the node reads below would cost 40 % of it every step. The samples past a bound
        # are cut after the run from the stored step data.
        if t < t_out[next_out[0]]:
            return True
        next_out[0] = min(next_out[0] + 1, t_out.size - 1)
        # the reference model ends when m1 reaches its pulley or M reaches its pulley
        p1 = mbs_.GetObjectOutputBody(b1, Position)
        pS = mbs_.GetObjectOutputBody(bS, Position)
        pM = mbs_.GetObjectOutputBody(bM, Position)
        if math.hypot(p1[0] - pS[0], p1[1] - pS[1]) <= l1_min:
            stop.append("l1_lower_bound")
        elif pM[1] >= 0.0:
            stop.append("l1_upper_bound")
        elif not (math.isfinite(p1[0]) and math.isfinite(pM[1])):
            stop.append("diverged")
        elif progress is not None and progress(t):
            stop.append("budget_exceeded")
        return not stop

    mbs.SetPreStepUserFunction(bounds)
    st, n = simulation_settings(opts, t0, t1, stiff_rope=scenario.rig.connection == "cable")
    st.timeIntegration.solverType = getattr(exu.DynamicSolverType,
                                            IMPLICIT_SOLVERS[opts["solver"]])
    status, message = "completed", ""
    printing = exu.config.printToConsole
    exu.config.printToConsole = False
    try:
        ok = mbs.SolveDynamic(st)
        if not ok:
            status, message = "diverged", "Exudyn's solver did not converge"
    except Exception as exc:  # Exudyn raises on a failed Newton step / singular system
        status, message = "diverged", f"Exudyn: {exc}".strip()
    finally:
        exu.config.printToConsole = printing
    data = {k: np.asarray(mbs.GetSensorStoredData(v)) for k, v in rig.sensors.items()}
    t = data["M_pos"][:, 0] if data["M_pos"].size else np.zeros(0)
    # a run that failed before its first step stores nothing: three empty columns
    vals = {k: v[:, 1:] if v.ndim == 2 and v.shape[0] else np.zeros((0, 3))
            for k, v in data.items()}
    finite = np.ones(t.size, bool)
    for v in vals.values():
        finite &= np.isfinite(v).all(axis=1)
    keep = np.cumprod(finite).astype(bool)
    if not np.all(keep):
        status = "diverged"
    if stop and status == "completed":
        status = stop[0]
    # samples at or past the bound belong to the stopped model no longer
    l1 = np.hypot(vals["m1_pos"][:, 0] - vals["slider_pos"][:, 0],
                  vals["m1_pos"][:, 1] - vals["slider_pos"][:, 1])
    inside = (l1 > l1_min) & (vals["M_pos"][:, 1] < 0.0)
    if status == "diverged":
        status = bound_before_divergence(inside, finite, l1 <= l1_min) or status
    keep &= np.cumprod(inside).astype(bool)
    raw = RawRun(t=t[keep], data={k: v[keep] for k, v in vals.items()}, status=status,
                 message=message, t_final=float(t[keep][-1]) if np.any(keep) else t0)
    return raw, rig


def _hermite(t: np.ndarray, x: np.ndarray, v: np.ndarray,
             tq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite interpolation of samples x with derivatives v at times t (s) onto tq:
    values and their time derivatives. The spline is built on the steps that bracket tq
    only: a Hermite piece depends on its two ends alone, so it is the same piece as on every
    step, without fitting 10^5 steps for a few hundred output times."""
    if t.size == 1:
        return np.repeat(x[:1], tq.size, axis=0), np.repeat(v[:1], tq.size, axis=0)
    right = np.clip(np.searchsorted(t, tq), 1, t.size - 1)
    nodes = np.unique(np.concatenate((right - 1, right)))
    spline = CubicHermiteSpline(t[nodes], x[nodes], v[nodes], axis=0)
    return spline(tq), spline(tq, 1)


def resample(scenario: Scenario, raw: RawRun, t_out: np.ndarray,
             opts: dict[str, Any]) -> EngineRun:
    """The step data resampled onto the output times the run reached, model frame."""
    act = ActuatorSet.from_scenario(scenario)
    # Exudyn's step times carry round-off (5e-14 s after 5 s): an output time within that of
    # the last step is still inside the run
    tol = 1e-9 * max(1.0, abs(raw.t_final))
    if raw.status == "completed":
        tq = t_out
    else:
        tq = t_out[t_out <= raw.t_final + tol]
    d = raw.data

    def body(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        p, v = _hermite(raw.t, d[f"{name}_pos"][:, :2], d[f"{name}_vel"][:, :2], tq)
        # Exudyn y up -> model Y down
        return p[:, 0], -p[:, 1], v[:, 0], -v[:, 1]

    xS, _, vxS, _ = body("slider")
    xM, yM, _, vyM = body("M")
    m2 = body("m2") if "m2_pos" in raw.data else ()
    world = WorldState(xS, vxS, xM, yM, vyM, *body("m1"), *m2)
    tension = np.interp(tq, raw.t, d["tension"][:, 0])
    state = geometry.generalized_state(world, scenario.rig.l20)

    n = tq.size
    F_em = np.zeros(n)
    friction = np.zeros(n)
    for i in range(n):
        if scenario.coils.enabled:
            F_em[i] = act.solenoid_force(tq[i], yM[i])
        if scenario.friction.model != "none":
            T0 = (act.quasi_static_tension(tq[i], yM[i])
                  if scenario.friction.normal_tension == "quasi_static" else tension[i])
            friction[i] = act.friction_jump(state[i, 2], state[i, 4], vxS[i], T0)
    attrs = {
        "t_final": raw.t_final,
        "n_steps": int(raw.t.size - 1),
        "solver": opts["solver"],
        "timestep": opts["timestep"],
        "cable_stiffness": opts["cable_stiffness"],
        "cable_damping": opts["cable_damping"],
        "regularization_force": opts["regularization_force"],
        "engine_cable": "ReevingSystemSprings: axial spring-damper, compression limited to "
                        "about -regularization_force (tension-only up to that)",
    }
    if raw.message:
        attrs["message"] = raw.message
    return EngineRun(tq, world, tension, friction, F_em, tension <= 0.0, raw.status,
                     attrs=attrs)


class ExudynBackend(EngineBackend):
    """The rig on Exudyn (see the module docstring for what is native and what is added)."""

    name = "exudyn"
    capabilities = ENGINE_CAPABILITIES
    OPTIONS = {
        "timestep": Option(float, 1e-4, positive, "fixed step h of the integrator (s)"),
        "solver": Option(str, "generalized_alpha", _solver_check,
                         "implicit solver: generalized_alpha | trapezoidal_index2"),
        "spectral_radius": Option(float, 0.9, _fraction,
                                  "generalized-alpha spectral radius at infinity (-)"),
        "cable_stiffness": Option(float, 1e8, within(1e3, 1e12),
                                  "axial stiffness EA of the cable (N); stiffness EA/L"),
        "cable_damping": Option(float, 4.0e4, non_negative,
                                "axial damping DA of the cable (N s); damping DA/L"),
        "regularization_force": Option(float, 0.01, positive,
                                       "reeving regularization force F_reg (N): compression is "
                                       "limited to about -F_reg"),
        "link_stiffness": Option(float, 0.0, non_negative,
                                 "stiffness (N/m) of the tension-only m1-m2 rope (connection "
                                 "'cable'); 0: the rig's rig.link_cable_stiffness"),
        "link_cable_damping_ratio": Option(float, 0.05, non_negative,
                                           "damping ratio of the tension-only m1-m2 rope "
                                           "(connection 'cable')"),
    }

    # Measured to meet the agreement targets (position error < 1e-5 m on engine_agreement).
    # The rope link (connection "cable") at 1e8 N/m: 3.9e-6 m against the reference's rigid
    # link on engine_agreement with connection = "cable" (1e7: 1.3e-5 m, the rig's 1e5:
    # 1.0e-3 m; docs/engines.md)
    ACCURATE_OPTIONS = {"timestep": 1e-4, "cable_stiffness": 1e8,
                        "cable_damping": 4.0e4, "regularization_force": 0.01,
                        "link_stiffness": 1e8}
    #: timesteps (s) of the refinement study
    TIMESTEPS = (4e-4, 2e-4, 1e-4, 5e-5)

    def engine_version(self) -> str:
        return f"exudyn {exu.__version__}"

    def rope_stiffness(self, scenario: Scenario) -> float:
        # the m1-m2 rope is a spring-damper user force: its elastic energy is the rig's
        # (the cable's own, T^2 L / 2 EA below 1e-5 J, is not counted, as in the reference)
        return link_stiffness(scenario, resolve_options(scenario, self.name, self.OPTIONS))

    def _run(self, scenario: Scenario, opts: dict[str, Any], times: np.ndarray,
             y0: np.ndarray, progress: Progress) -> EngineRun:
        raw, rig = run_rig(scenario, y0, times, opts, progress)
        # the system holds Python user functions whose closures hold the system: a cycle
        # through C++ that Python's collector cannot see, so without the reset every run's
        # step sensors (about 3 MB per simulated second) stay in memory for good
        rig.SC.Reset()
        return resample(scenario, raw, times, opts)
