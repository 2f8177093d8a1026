"""The MuJoCo backend: the rig of ``rig.xml`` driven and loaded by pendulab's shared actuators.

What MuJoCo represents natively: the point masses M, m1, m2 on planar slide joints, gravity,
the cable as one spatial tendon M -> O1 -> O2 -> m1 through sites (zero-radius frictionless
pulleys) whose upper length limit makes it tension-only (it goes slack and re-tensions with a
stiff, critically damped constraint), the m1-m2 link as a tendon spring-damper (``spring``) or
a limited tendon (``cable``, a tension-only rope), the sine-driven slider as a heavy undamped
joint spring of natural frequency omega started on the sine (``rig.SLIDER_OSCILLATOR_ARMATURE``),
the crank-slider as a closed chain (crank and rod hinges, ``connect`` equality), RK4
integration and the constraint forces. A frictionless run without coils and without the crank
is MuJoCo alone: ``mj_step`` runs its steps between two output times in C, with no callback.
What pendulab adds otherwise, in the control callback at every RK4 stage: in crank mode the
crank hinge's computed force (feed-forward plus a stiff PD term on its heavy armature, tracking
the servo angle of the shared ``CrankDrive``), the solenoid force on M and the
tension-dependent pulley friction (the shared kernels; MuJoCo's own tendon ``frictionloss`` is
a constant), and the mapping of the engine's world positions back to (l1, l2, phi1, phi2). The
cable is always tension-only: bilateral scenarios run, and samples where the engine cable went
slack are marked ``slack``.

The cable tension is the force of the tendon-limit row of ``efc_force``, read after
``mj_forward`` at each output time (after ``mj_step`` the constraint forces belong to RK4's
last stage). With ``friction.normal_tension = "dynamic"`` the normal tension comes from M's
equation with M's acceleration of the previous RK4 stage (a lag of half a step).
"""

from __future__ import annotations

import ctypes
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

from .data_layout import data_layout
from .native_control import control_callback
from .options import ACCURATE_OPTIONS, OPTIONS, TIMESTEPS, spec_options
from .rig import build_spec, compile_spec, initial_configuration, initial_qvel
from .stage_forces import U_GEO, U_IDX, U_OUT, U_P, fill_userdata, stage_forces, userdata_size


class _Forces:
    """pendulab's forces at every RK4 stage: crank computed force, solenoid, pulley friction.

    What the forces need besides the state is written into ``data.userdata``
    (:func:`.stage_forces.fill_userdata`). Without the crank the callback is the compiled
    native one (:func:`.native_control.control_callback`), which reads that block through the
    ``mjData*`` MuJoCo passes; in crank mode this object itself is the (Python) callback: the
    servo's target is tabulated per output interval in numpy, then the same compiled stage
    forces run on views of the block. Installed as ``mujoco.mjcb_control`` for the duration
    of a run that needs it (:attr:`needed`).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, scenario: Scenario,
                 opts: dict[str, Any], act: ActuatorSet):
        r = scenario.rig
        self.act = act
        self.M, self.g = float(r.M), float(r.g)
        w = float(opts["tracking_frequency"])
        self.kp, self.kd = w * w, 2.0 * w
        self.crank = scenario.excitation.kind == "crank"
        self.solenoid = bool(scenario.coils.enabled)
        self.friction = scenario.friction.model != "none"
        self.quasi_static = scenario.friction.normal_tension == "quasi_static"
        #: whether pendulab adds any force: otherwise the run is MuJoCo's alone
        self.needed = self.crank or self.solenoid or self.friction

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
        self.qpos, self.qvel = data.qpos, data.qvel
        self.qacc, self.qfrc = data.qacc, data.qfrc_applied
        self.t_base = 0.0
        self.half = 1.0
        self.loads = self.solenoid or self.friction
        idx = [self.q_M, self.v_M, self.q_s, self.v_s, self.q_x1, self.v_x1, self.q_z1,
               self.v_z1]
        geo = [self.zM0, self.xs0, self.x10, self.z10, self.M, self.g, self.solenoid,
               self.friction, self.quasi_static]
        ud = data.userdata
        fill_userdata(ud, model.nq, model.nv, np.array(idx, float), np.array(geo, float),
                      np.asarray(self.act.p, dtype=float))
        self.idx, self.geo, self.p = ud[U_IDX:U_GEO], ud[U_GEO:U_OUT], ud[U_P:]
        #: [F_em (N), T_R (N)] of the last stage
        self.out = ud[U_OUT:U_P]
        if self.needed and not self.crank:
            data_layout().check(model, data)

    @property
    def F_em(self) -> float:
        """Solenoid force on M (N, upward) of the last stage."""
        return float(self.out[0])

    @property
    def T_R(self) -> float:
        """Friction tension jump (N) of the last stage."""
        return float(self.out[1])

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
        if self.loads:
            stage_forces(t, qpos, self.qvel, self.qacc, qfrc, self.idx, self.geo, self.p,
                         self.out)


@dataclass
class Run:
    """A prepared MuJoCo run: model, data and the control callback (see :func:`prepare`)."""

    scenario: Scenario
    opts: dict[str, Any]
    model: mujoco.MjModel
    data: mujoco.MjData
    forces: _Forces
    timestep: float

    @property
    def callback(self) -> _Forces | ctypes._CFuncPtr | None:
        """What to install as ``mujoco.mjcb_control`` for this run: None when pendulab adds
        no force (MuJoCo then steps in C from one output time to the next), the native
        callback without the crank, the Python one with it."""
        if not self.forces.needed:
            return None
        return self.forces if self.forces.crank else control_callback()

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
        # MuJoCo checks every step for a non-finite or huge (> mjMAXVAL) position, velocity
        # or acceleration, resets the state and counts a warning: the counts tell
        warning = self.data.warning
        return any(warning[w].number > 0 for w in _BAD_WARNINGS)


_BAD_WARNINGS = tuple(int(w) for w in (mujoco.mjtWarning.mjWARN_BADQACC,
                                       mujoco.mjtWarning.mjWARN_BADQPOS,
                                       mujoco.mjtWarning.mjWARN_BADQVEL))


def prepare(scenario: Scenario, opts: dict[str, Any] | None = None, *, initial_state=None,
            t0: float | None = None, offscreen: tuple[int, int] | None = None,
            aspect: float = 4.0 / 3.0, physics_only: bool = False) -> Run:
    """Build the model for ``scenario`` and set its initial state (what the keyframe
    ``initial`` of :func:`.rig.build_spec` holds, without the compile that keyframe costs).

    ``physics_only`` drops what only draws (geoms, cameras, lights: MuJoCo places every geom
    at every RK4 stage; nothing collides and the bodies carry explicit inertials, so the
    dynamics is the same)."""
    if opts is None:
        opts = resolve_options(scenario, "mujoco", OPTIONS)
    spec = build_spec(scenario, initial_state=initial_state, t0=t0, offscreen=offscreen,
                      aspect=aspect, physics_only=physics_only, keyframe=False,
                      **spec_options(opts))
    spec.option.iterations = int(opts["iterations"])
    spec.option.tolerance = float(opts["tolerance"])
    act = ActuatorSet.from_scenario(scenario)
    spec.nuserdata = userdata_size(act.p)  # the forces' block (.stage_forces)
    model = compile_spec(spec)
    data = mujoco.MjData(model)  # qpos = qpos0: the bodies are placed at the initial state
    ic = initial_configuration(scenario, initial_state, t0)
    data.qvel[:] = initial_qvel(model, scenario, ic)
    data.time = ic.t0
    forces = _Forces(model, data, scenario, opts, act)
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


class _Sampler:
    """Reads the logged quantities at output times from ``xpos``/``qvel`` by precomputed
    flat indices: one numpy gather per sample instead of a name lookup per field."""

    def __init__(self, run: Run):
        m = run.model
        f = run.forces
        b = {name: m.body(name).id for name in ("M", "slider", "m1")}
        # rows of (x, y, vx, vy)-like columns: xpos flat index or qvel index, sign
        pos = [3 * b["slider"], 3 * b["M"], 3 * b["M"] + 2, 3 * b["m1"], 3 * b["m1"] + 2]
        vel = [f.v_s, f.v_M, f.v_x1, f.v_z1]
        self.m2 = run.scenario.rig.connection != "none"
        if self.m2:
            b2 = m.body("m2").id
            pos += [3 * b2, 3 * b2 + 2]
            vel += [int(m.jnt_dofadr[m.joint("m2_x").id]),
                    int(m.jnt_dofadr[m.joint("m2_z").id])]
        self.pos = np.array(pos)
        self.vel = np.array(vel)
        self.xpos = run.data.xpos.reshape(-1)
        self.qvel = run.data.qvel
        self.tendon = m.tendon("cable").id

    def columns(self, rows: list[np.ndarray]) -> dict[str, np.ndarray | None]:
        """The WorldState fields (model frame) from the stacked samples of :meth:`read`."""
        a = np.asarray(rows).reshape(len(rows), -1)
        n_pos = self.pos.size
        p, v = a[:, :n_pos], a[:, n_pos:]
        out: dict[str, np.ndarray | None] = {
            "X0": p[:, 0], "X0_dot": v[:, 0], "xM": p[:, 1], "yM": -p[:, 2],
            "yM_dot": -v[:, 1], "x1": p[:, 3], "y1": -p[:, 4], "vx1": v[:, 2], "vy1": -v[:, 3],
            "x2": None, "y2": None, "vx2": None, "vy2": None}
        if self.m2:
            out.update(x2=p[:, 5], y2=-p[:, 6], vx2=v[:, 4], vy2=-v[:, 5])
        return out

    def read(self) -> np.ndarray:
        """The current positions and velocities as one flat array (engine frame)."""
        return np.concatenate((self.xpos[self.pos], self.qvel[self.vel]))


def cable_tension(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """Tension (N) of the cable: the force of its tendon-limit row (0 while slack)."""
    tid = m.tendon("cable").id
    n = d.nefc
    # a handful of rows (cable limit, rope limit, crank closure): a plain loop is cheapest
    types, ids = d.efc_type, d.efc_id
    for i in range(n):
        if types[i] == _LIMIT_TENDON and ids[i] == tid:
            return float(d.efc_force[i])
    return 0.0


_LIMIT_TENDON = int(mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON)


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
        run = prepare(scenario, opts, initial_state=y0, t0=float(times[0]), physics_only=True)
        previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(run.callback)
        try:
            return stepped(run, times, progress)
        finally:
            mujoco.set_mjcb_control(previous)


def stepped(run: Run, times: np.ndarray, progress: Progress) -> EngineRun:
    """Step the prepared ``run`` over the output times ``times`` (s, ``times[0]`` its start),
    sampling at each; the caller has installed ``run.callback`` (or, for runs on several
    threads, the native callback every one of them uses)."""
    scenario, opts = run.scenario, run.opts
    r = scenario.rig
    sampler = _Sampler(run)
    rows: list[np.ndarray] = []
    tension: list[float] = []
    F_em: list[float] = []
    T_R: list[float] = []
    status = "completed"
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
        row = sampler.read()
        T = cable_tension(run.model, run.data)
        # stop stepping at a bound: the model ends there, with the bound's status
        # (row: X0, xM, zM, x1, z1, ...: model Y = -z)
        why = l1_bound(math.hypot(row[3] - row[0], row[4]), -row[2], row[0],
                       not T > 0.0, r)
        if why:
            status = why
            break
        rows.append(row)
        tension.append(T)
        F_em.append(run.forces.F_em)
        T_R.append(run.forces.T_R)
    n = len(rows)
    has_m2 = r.connection != "none"
    world = (WorldState(**{k: v for k, v in sampler.columns(rows).items() if v is not None})
         if n else WorldState.empty(has_m2))
    tension_a = np.asarray(tension, dtype=float)
    return EngineRun(
    times[:n], world, tension_a, np.asarray(T_R, dtype=float),
    np.asarray(F_em, dtype=float), ~(tension_a > 0.0), status,
    attrs={"engine_cable": "tension-only tendon limit (slack where it carries no "
                           "tension, also for cable = 'bilateral')",
           "timestep": float(opts["timestep"]), "integrator": opts["integrator"],
           "solref": list(spec_options(opts)["solref"]),
           "link_solref": list(spec_options(opts)["link_solref"]),
           "solimp": list(opts["solimp"]),
           "tracking_frequency": float(opts["tracking_frequency"]),
           "normal_tension_lag": ("half an RK4 step (M's acceleration of the previous "
                                  "stage)" if scenario.friction.normal_tension ==
                                  "dynamic" else "none")})

