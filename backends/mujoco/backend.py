"""The MuJoCo backend: the rig of ``rig.xml`` driven and loaded by pendulab's shared actuators.

What MuJoCo represents natively: the point masses M, m1, m2 on planar slide joints, gravity,
the cable as one spatial tendon M -> O1 -> O2 -> m1 through sites (zero-radius frictionless
pulleys) whose upper length limit makes it tension-only (it goes slack and re-tensions with a
stiff, critically damped constraint), the m1-m2 link as a tendon spring-damper (``spring``) or
a limited tendon (``cable``, a tension-only rope), the crank-slider as a closed chain (crank
and rod hinges, ``connect`` equality), RK4 integration and the constraint forces. What pendulab
adds on top, in the control callback at every RK4 stage: the slider's computed force
(feed-forward X0'' of the shared excitation plus a stiff PD term on a heavily armatured slide
joint; in crank mode the same on the crank hinge, tracking the servo angle of the shared
``CrankDrive``), the solenoid force on M and the tension-dependent pulley friction (the shared
kernels; MuJoCo's own tendon ``frictionloss`` is a constant), and the mapping of the engine's
world positions back to (l1, l2, phi1, phi2). The cable is always tension-only: bilateral
scenarios run, and samples where the engine cable went slack are marked ``slack``.

The cable tension is the force of the tendon-limit row of ``efc_force``, read after
``mj_forward`` at each output time (after ``mj_step`` the constraint forces belong to RK4's
last stage). With ``friction.normal_tension = "dynamic"`` the normal tension comes from M's
equation with M's acceleration of the previous RK4 stage (a lag of half a step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from pendulab.backend import (
    ENGINE_CAPABILITIES,
    EngineBackend,
    EngineRun,
    Progress,
    l1_bound,
    resolve_options,
)
from pendulab.models.actuators.crank import CrankDrive
from pendulab.models.actuators.shared import ActuatorSet
from pendulab.models.geometry import WorldState
from pendulab.scenario import Scenario

from .options import ACCURATE_OPTIONS, OPTIONS, TIMESTEPS, spec_options
from .rig import build_spec, compile_spec


class _Forces:
    """The scalar control callback: slider/crank computed force, solenoid, pulley friction.

    Installed as ``mujoco.mjcb_control`` for the duration of a run; MuJoCo calls it at every
    RK4 stage with the stage's time and state. The MjData arrays are cached views (their
    buffers never move), so each call is plain scalar arithmetic.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, scenario: Scenario,
                 opts: dict[str, Any]):
        r = scenario.rig
        self.act = ActuatorSet.from_scenario(scenario)
        self.M, self.g = float(r.M), float(r.g)
        w = float(opts["tracking_frequency"])
        self.kp, self.kd = w * w, 2.0 * w
        self.crank = scenario.excitation.kind == "crank"
        self.solenoid = bool(scenario.coils.enabled)
        self.friction = scenario.friction.model != "none"
        self.quasi_static = scenario.friction.normal_tension == "quasi_static"

        def dof(name: str) -> int:
            return int(model.jnt_dofadr[model.joint(name).id])

        def qadr(name: str) -> int:
            return int(model.jnt_qposadr[model.joint(name).id])

        self.q_M, self.v_M = qadr("M_z"), dof("M_z")
        self.q_s, self.v_s = qadr("slider_x"), dof("slider_x")
        self.q_x1, self.v_x1 = qadr("m1_x"), dof("m1_x")
        self.q_z1, self.v_z1 = qadr("m1_z"), dof("m1_z")
        self.zM0 = float(model.body("M").pos[2])
        self.xs0 = float(model.body("slider").pos[0])
        self.x10 = float(model.body("m1").pos[0])
        self.z10 = float(model.body("m1").pos[2])
        if self.crank:
            self.cd = CrankDrive.from_scenario(scenario)
            self.q_c, self.v_c = qadr("crank_angle"), dof("crank_angle")
            self.inertia = float(model.dof_armature[self.v_c])
            self._table: tuple[list[float], ...] = ([], [], [])
        else:
            self.inertia = float(model.dof_armature[self.v_s] +
                                 model.body_mass[model.body("slider").id])
        self.qpos, self.qvel = data.qpos, data.qvel
        self.qacc, self.qfrc = data.qacc, data.qfrc_applied
        self.t_base = 0.0
        self.half = 1.0
        self.F_em = 0.0
        self.T_R = 0.0

    def set_interval(self, t_start: float, h: float, n: int) -> None:
        """Tabulate the servo's target at the RK4 stage times of n steps of h (s) from t_start.

        ``CrankDrive`` is vectorised numpy: one call per output interval instead of one per
        stage keeps the callback scalar.
        """
        self.t_base, self.half = float(t_start), 0.5 * float(h)
        if self.crank:
            ts = t_start + self.half * np.arange(2 * n + 1)
            al, ald, aldd = self.cd.servo_state(ts)
            self._table = (np.asarray(al).tolist(), np.asarray(ald).tolist(),
                           np.asarray(aldd).tolist())

    def __call__(self, m, d) -> None:
        t = d.time
        qpos, qvel, qfrc = self.qpos, self.qvel, self.qfrc
        if self.crank:
            k = int(round((t - self.t_base) / self.half))
            if 0 <= k < len(self._table[0]) and abs(t - self.t_base - k * self.half) < 1e-9:
                al, ald, aldd = self._table[0][k], self._table[1][k], self._table[2][k]
            else:  # outside the tabulated interval (the first mj_forward)
                al, ald, aldd = (float(v) for v in self.cd.servo_state(t))
            e = al - qpos[self.q_c]
            ed = ald - qvel[self.v_c]
            qfrc[self.v_c] = self.inertia * (aldd + self.kp * e + self.kd * ed)
            X0 = self.xs0 + qpos[self.q_s]
            X0d = qvel[self.v_s]
        else:
            Xr, Xrd, Xrdd = self.act.excitation(t)
            X0 = self.xs0 + qpos[self.q_s]
            X0d = qvel[self.v_s]
            qfrc[self.v_s] = self.inertia * (Xrdd + self.kp * (Xr - X0) + self.kd * (Xrd - X0d))
        yM = -(self.zM0 + qpos[self.q_M])
        F = self.act.solenoid_force(t, yM) if self.solenoid else 0.0
        qfrc[self.v_M] = F  # upward on M = world +z
        self.F_em = F
        if self.friction:
            dx = self.x10 + qpos[self.q_x1] - X0
            dy = -(self.z10 + qpos[self.q_z1])  # model Y of m1 below the slider line
            l1 = math.hypot(dx, dy)
            vx, vy = qvel[self.v_x1] - X0d, -qvel[self.v_z1]
            l1d = (dx * vx + dy * vy) / l1
            phi1 = math.atan2(dx, dy)
            if self.quasi_static:
                T0 = self.M * self.g - F
            else:
                # M z'' = T - M g + F_em, with z'' of the previous RK4 stage (half-step lag)
                T0 = self.M * (self.qacc[self.v_M] + self.g) - F
            T_R = self.act.friction_jump(phi1, l1d, X0d, T0)
            # T_R more tension on m1's side: a pull on m1 towards O2 along the cable
            ux, uz = dx / l1, -dy / l1
            qfrc[self.v_x1] = -T_R * ux
            qfrc[self.v_z1] = -T_R * uz
            self.T_R = T_R


@dataclass
class Run:
    """A prepared MuJoCo run: model, data and the control callback (see :func:`prepare`)."""

    scenario: Scenario
    opts: dict[str, Any]
    model: mujoco.MjModel
    data: mujoco.MjData
    forces: _Forces
    timestep: float

    def advance(self, t_target: float) -> None:
        """Step to ``t_target`` (s) exactly: n equal steps no longer than the timestep."""
        m, d = self.model, self.data
        span = t_target - d.time
        if span <= 0:
            mujoco.mj_forward(m, d)
            return
        n = max(1, math.ceil(span / self.timestep * (1 - 1e-12)))
        h = span / n
        m.opt.timestep = h
        self.forces.set_interval(d.time, h, n)
        mujoco.mj_step(m, d, n)
        # the clock accumulates n roundings of h: pin it to the output time
        d.time = t_target
        mujoco.mj_forward(m, d)

    def diverged(self) -> bool:
        d = self.data
        bad = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
               mujoco.mjtWarning.mjWARN_BADQVEL)
        if any(d.warning[int(w)].number > 0 for w in bad):
            return True
        return not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)))


def prepare(scenario: Scenario, opts: dict[str, Any] | None = None, *, initial_state=None,
            t0: float | None = None, offscreen: tuple[int, int] | None = None,
            aspect: float = 4.0 / 3.0) -> Run:
    """Build the model for ``scenario`` and set its initial state (keyframe ``initial``)."""
    if opts is None:
        opts = resolve_options(scenario, "mujoco", OPTIONS)
    spec = build_spec(scenario, initial_state=initial_state, t0=t0, offscreen=offscreen,
                      aspect=aspect, **spec_options(opts))
    spec.option.iterations = int(opts["iterations"])
    spec.option.tolerance = float(opts["tolerance"])
    model = compile_spec(spec)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("initial").id)
    forces = _Forces(model, data, scenario, opts)
    return Run(scenario, opts, model, data, forces, float(opts["timestep"]))


def read_world(run: Run) -> dict[str, float | None]:
    """The current world state of ``run`` in the model frame (after ``mj_forward``): the
    fields of :class:`~pendulab.models.geometry.WorldState` (m2's None without m2)."""
    m, d = run.model, run.data
    xs = d.xpos
    vel = d.qvel
    bM, bs, b1 = m.body("M").id, m.body("slider").id, m.body("m1").id
    f = run.forces
    out = {"X0": float(xs[bs][0]), "X0_dot": float(vel[f.v_s]),
           "xM": float(xs[bM][0]), "yM": float(-xs[bM][2]), "yM_dot": float(-vel[f.v_M]),
           "x1": float(xs[b1][0]), "y1": float(-xs[b1][2]),
           "vx1": float(vel[f.v_x1]), "vy1": float(-vel[f.v_z1]),
           "x2": None, "y2": None, "vx2": None, "vy2": None}
    if run.scenario.rig.connection != "none":
        b2 = m.body("m2").id
        out.update(x2=float(xs[b2][0]), y2=float(-xs[b2][2]),
                   vx2=float(vel[m.jnt_dofadr[m.joint("m2_x").id]]),
                   vy2=float(-vel[m.jnt_dofadr[m.joint("m2_z").id]]))
    return out


def cable_tension(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """Tension (N) of the cable: the force of its tendon-limit row (0 while slack)."""
    tid = m.tendon("cable").id
    n = d.nefc
    rows = np.flatnonzero((d.efc_type[:n] == mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON)
                          & (d.efc_id[:n] == tid))
    return float(d.efc_force[rows[0]]) if rows.size else 0.0


class MujocoBackend(EngineBackend):
    """MuJoCo: tendon cable over site pulleys, slide-joint point masses, RK4."""

    name = "mujoco"
    capabilities = ENGINE_CAPABILITIES
    OPTIONS = OPTIONS
    ACCURATE_OPTIONS = ACCURATE_OPTIONS
    TIMESTEPS = TIMESTEPS

    def engine_version(self) -> str:
        return f"mujoco {mujoco.__version__}"

    def _run(self, scenario: Scenario, opts: dict[str, Any], times: np.ndarray,
             y0: np.ndarray, progress: Progress) -> EngineRun:
        r = scenario.rig
        run = prepare(scenario, opts, initial_state=y0, t0=float(times[0]))
        rows: list[dict[str, float | None]] = []
        tension: list[float] = []
        F_em: list[float] = []
        T_R: list[float] = []
        status = "completed"
        previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(run.forces)
        try:
            mujoco.mj_forward(run.model, run.data)
            for k, t in enumerate(times):
                if k:
                    run.advance(float(t))
                    if progress(float(t)):
                        status = "budget_exceeded"
                        break
                if run.diverged():
                    status = "diverged"
                    break
                w = read_world(run)
                T = cable_tension(run.model, run.data)
                # stop stepping at a bound: the model ends there, with the bound's status
                why = l1_bound(math.hypot(w["x1"] - w["X0"], w["y1"]), w["yM"], w["X0"],
                               not T > 0.0, r)
                if why:
                    status = why
                    break
                rows.append(w)
                tension.append(T)
                F_em.append(run.forces.F_em)
                T_R.append(run.forces.T_R)
        finally:
            mujoco.set_mjcb_control(previous)
        n = len(rows)
        world = WorldState.from_rows(rows, r.connection != "none")
        tension_a = np.asarray(tension, dtype=float)
        return EngineRun(
            times[:n], world, tension_a, np.asarray(T_R, dtype=float),
            np.asarray(F_em, dtype=float), ~(tension_a > 0.0), status,
            attrs={"engine_cable": "tension-only tendon limit (slack where it carries no "
                                   "tension, also for cable = 'bilateral')",
                   "timestep": float(opts["timestep"]), "integrator": opts["integrator"],
                   "solref": list(spec_options(opts)["solref"]),
                   "solimp": list(opts["solimp"]),
                   "tracking_frequency": float(opts["tracking_frequency"]),
                   "normal_tension_lag": ("half an RK4 step (M's acceleration of the previous "
                                          "stage)" if scenario.friction.normal_tension ==
                                          "dynamic" else "none")})

