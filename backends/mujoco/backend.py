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
import time as _time
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from pendulab.backend import (
    ENGINE_CAPABILITIES,
    Option,
    initial_vector,
    output_times,
    positive,
    require_smooth_friction,
    resolve_options,
)
from pendulab.scenario import Scenario

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")


def _check_integrator(v: str) -> str | None:
    return None if v in INTEGRATORS else "must be one of " + ", ".join(INTEGRATORS)


def _check_solref(v: list) -> str | None:
    if len(v) != 2 or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
        return "expected [time constant (s), damping ratio]"
    if v[0] < 0 or v[1] <= 0:
        return "needs time constant >= 0 (0: 5 timesteps) and damping ratio > 0"
    return None


def _check_solimp(v: list) -> str | None:
    if len(v) != 3 or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
        return "expected [dmin, dmax, width]"
    if not (0 < v[0] <= v[1] < 1 and v[2] > 0):
        return "needs 0 < dmin <= dmax < 1 and width > 0"
    return None


OPTIONS = {
    "timestep": Option(float, 1e-4, positive, "integrator step (s); output times are met "
                                              "exactly by shortening the steps of an interval"),
    "integrator": Option(str, "RK4", _check_integrator, "MuJoCo integrator; only RK4 is high "
                                                        "order"),
    "solref": Option(list, [0.0, 1.0], _check_solref,
                     "[time constant (s), damping ratio] of the cable limit, the rope link and "
                     "the crank closure; time constant 0: 5 timesteps (docs/engines.md)"),
    "solimp": Option(list, [0.99, 0.9999, 0.001], _check_solimp,
                     "[dmin, dmax, width (m)] impedance of the same constraints"),
    "tracking_frequency": Option(float, 1000.0, positive,
                                 "natural frequency (rad/s) of the critically damped PD term of "
                                 "the slider (sine) or crank (crank mode) computed force"),
    "iterations": Option(int, 50, positive, "constraint solver iterations"),
    "tolerance": Option(float, 1e-12, positive, "constraint solver tolerance"),
}

#: the options that meet the issue's accuracy targets (< 1e-5 m frictionless, < 2e-5 m with
#: friction and solenoid, crank slider within 1e-5 m of X0 over the 5 s agreement runs)
ACCURATE_OPTIONS: dict[str, Any] = {"timestep": 1e-4, "integrator": "RK4"}


def spec_options(opts: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments of :func:`.rig.build_spec` from resolved options."""
    dt = opts["timestep"]
    tc = opts["solref"][0] or 5.0 * dt
    return {"timestep": dt, "integrator": opts["integrator"],
            "solref": (float(tc), float(opts["solref"][1])),
            "solimp": tuple(float(v) for v in opts["solimp"])}


class _Forces:
    """The scalar control callback: slider/crank computed force, solenoid, pulley friction.

    Installed as ``mujoco.mjcb_control`` for the duration of a run; MuJoCo calls it at every
    RK4 stage with the stage's time and state. The MjData arrays are cached views (their
    buffers never move), so each call is plain scalar arithmetic.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, scenario: Scenario,
                 opts: dict[str, Any]):
        from pendulab.models.actuators.shared import ActuatorSet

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
            from pendulab.models.actuators.crank import CrankDrive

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
    from .rig import build_spec, compile_spec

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


@dataclass
class Sample:
    """World positions (model frame, m) and velocities (m/s) of one logged state."""

    X0: float
    X0_dot: float
    xM: float
    yM: float
    yM_dot: float
    x1: float
    y1: float
    vx1: float
    vy1: float
    x2: float
    y2: float
    vx2: float
    vy2: float
    tension: float
    slack: bool


def read_sample(run: Run) -> Sample:
    """The current state of ``run`` in the model frame (after ``mj_forward``)."""
    m, d = run.model, run.data
    xs = d.xpos
    vel = d.qvel
    bM, bs, b1 = m.body("M").id, m.body("slider").id, m.body("m1").id
    f = run.forces
    X0, X0d = float(xs[bs][0]), float(vel[f.v_s])
    x1, y1 = float(xs[b1][0]), float(-xs[b1][2])
    vx1, vy1 = float(vel[f.v_x1]), float(-vel[f.v_z1])
    if run.scenario.rig.connection != "none":
        b2 = m.body("m2").id
        x2, y2 = float(xs[b2][0]), float(-xs[b2][2])
        vx2 = float(vel[m.jnt_dofadr[m.joint("m2_x").id]])
        vy2 = float(-vel[m.jnt_dofadr[m.joint("m2_z").id]])
    else:
        # no m2: report it where models.geometry puts it (phi2 = l2 = 0), l20 below m1
        x2, y2, vx2, vy2 = x1, y1 + run.scenario.rig.l20, vx1, vy1
    tension = cable_tension(m, d)
    return Sample(X0, X0d, float(xs[bM][0]), float(-xs[bM][2]), float(-vel[f.v_M]),
                  x1, y1, vx1, vy1, x2, y2, vx2, vy2, tension, not tension > 0.0)


def cable_tension(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """Tension (N) of the cable: the force of its tendon-limit row (0 while slack)."""
    tid = m.tendon("cable").id
    n = d.nefc
    rows = np.flatnonzero((d.efc_type[:n] == mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON)
                          & (d.efc_id[:n] == tid))
    return float(d.efc_force[rows[0]]) if rows.size else 0.0


def generalized_state(samples: list[Sample], l20: float, connection: str) -> np.ndarray:
    """(n, 8) [l1, l2, phi1, phi2, rates] from world positions and velocities, analytically."""
    from pendulab.models import geometry

    a = {k: np.array([getattr(s, k) for s in samples]) for k in Sample.__dataclass_fields__}
    g = geometry.generalized_from_positions(a["X0"], a["x1"], a["y1"], a["x2"], a["y2"], l20)
    dx1, dy1 = a["x1"] - a["X0"], a["y1"]
    dvx1, dvy1 = a["vx1"] - a["X0_dot"], a["vy1"]
    r1 = dx1 * dx1 + dy1 * dy1
    l1d = (dx1 * dvx1 + dy1 * dvy1) / np.sqrt(r1)
    # phi1 = atan2(dx, dy): phi1' = (dy dx' - dx dy') / r^2
    p1d = (dy1 * dvx1 - dx1 * dvy1) / r1
    y = np.zeros((len(samples), 8))
    y[:, 0], y[:, 2], y[:, 4], y[:, 6] = g["l1"], g["phi1"], l1d, p1d
    if connection != "none":
        dx2, dy2 = a["x2"] - a["x1"], a["y2"] - a["y1"]
        dvx2, dvy2 = a["vx2"] - a["vx1"], a["vy2"] - a["vy1"]
        r2 = dx2 * dx2 + dy2 * dy2
        y[:, 3] = g["phi2"]
        y[:, 7] = (dy2 * dvx2 - dx2 * dvy2) / r2
        if connection == "spring":
            y[:, 1] = g["l2"]
            y[:, 5] = (dx2 * dvx2 + dy2 * dvy2) / np.sqrt(r2)
    return y


def _energy(scenario: Scenario, a: dict[str, np.ndarray], y: np.ndarray) -> np.ndarray:
    """T + U (J) from the engine's own positions and velocities (Y down: U = -m g Y)."""
    r = scenario.rig
    E = 0.5 * r.M * a["yM_dot"] ** 2 - r.M * r.g * a["yM"]
    E += 0.5 * r.m1 * (a["vx1"] ** 2 + a["vy1"] ** 2) - r.m1 * r.g * a["y1"]
    if r.connection != "none":
        E += 0.5 * r.m2 * (a["vx2"] ** 2 + a["vy2"] ** 2) - r.m2 * r.g * a["y2"]
    if r.connection == "spring":
        E += 0.5 * r.k * y[:, 1] ** 2
    return E


class MujocoBackend:
    """MuJoCo: tendon cable over site pulleys, slide-joint point masses, RK4."""

    name = "mujoco"
    capabilities = ENGINE_CAPABILITIES

    def check(self, scenario: Scenario) -> dict[str, Any]:
        """Resolve ``[backends.mujoco]``; raise UnsupportedScenario for what is not modelled."""
        opts = resolve_options(scenario, self.name, OPTIONS)
        require_smooth_friction(scenario, self.name)
        return opts

    def simulate(self, scenario: Scenario, *, t_eval=None, initial_state=None):
        from pendulab.progress import bar
        from pendulab.trajectory import make_trajectory

        opts = self.check(scenario)
        times = output_times(scenario, t_eval)
        y0 = initial_vector(scenario, initial_state)
        r = scenario.rig
        start = _time.perf_counter()
        run = prepare(scenario, opts, initial_state=y0, t0=float(times[0]))
        samples: list[Sample] = []
        F_em: list[float] = []
        T_R: list[float] = []
        status = "completed"
        previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(run.forces)
        try:
            mujoco.mj_forward(run.model, run.data)
            with bar(float(times[-1] - times[0]), "mujoco", "s") as pb:
                for k, t in enumerate(times):
                    if k:
                        run.advance(float(t))
                        pb.update(float(t - times[k - 1]))
                    if run.diverged():
                        status = "diverged"
                        break
                    s = read_sample(run)
                    l1 = math.hypot(s.x1 - s.X0, s.y1)
                    if l1 <= 0.0:
                        status = "l1_lower_bound"
                        break
                    if s.yM <= 0.0 or (not s.slack and l1 >= r.Ln - r.s - s.X0):
                        status = "l1_upper_bound"
                        break
                    samples.append(s)
                    F_em.append(run.forces.F_em)
                    T_R.append(run.forces.T_R)
        finally:
            mujoco.set_mjcb_control(previous)
        wall = _time.perf_counter() - start
        n = len(samples)
        y = generalized_state(samples, r.l20, r.connection) if n else np.zeros((0, 8))
        a = {k: np.array([getattr(s, k) for s in samples], dtype=float)
             for k in Sample.__dataclass_fields__}
        energy = _energy(scenario, a, y) if n else np.zeros(0)
        positions = {k: a[k] for k in ("xM", "yM", "x1", "y1", "x2", "y2")}
        cable_length = a["yM"] + r.s + a["X0"] + np.hypot(a["x1"] - a["X0"], a["y1"])
        return make_trajectory(
            scenario, times[:n], y, X0=a["X0"], tension=a["tension"],
            friction=np.asarray(T_R), F_em=np.asarray(F_em), energy=energy, status=status,
            backend=self.name, engine_version=f"mujoco {mujoco.__version__}", wall_time=wall,
            positions=positions, slack=a["slack"].astype(bool),
            extra={"cable_stretch": (cable_length - r.Ln, "m"),
                   "yM_dot": (a["yM_dot"], "m/s")},
            attrs={"engine_cable": "tension-only tendon limit (slack where it carries no "
                                   "tension, also for cable = 'bilateral')",
                   "timestep": float(opts["timestep"]), "integrator": opts["integrator"],
                   "solref": list(spec_options(opts)["solref"]),
                   "solimp": list(opts["solimp"]),
                   "tracking_frequency": float(opts["tracking_frequency"]),
                   "normal_tension_lag": ("half an RK4 step (M's acceleration of the previous "
                                          "stage)" if scenario.friction.normal_tension ==
                                          "dynamic" else "none")})
