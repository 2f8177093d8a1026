"""Build the MuJoCo model of one scenario from ``rig.xml`` through :class:`mujoco.MjSpec`.

``rig.xml`` is the template (every element named); :func:`build_spec` sets the scenario's
masses, geometry, cable length, link and drive on it, places each body at its initial
position (so every joint starts at qpos = 0 and ``d.xpos`` is the world position), frames the
fixed camera ``front`` and adds a keyframe ``initial`` with the initial velocities, so that an
exported file opens in MuJoCo's viewer in the scenario's starting state.

Frames: world x = model X, world z = -model Y, rig in the plane y = 0 (see ``rig.xml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from pendulab.models import geometry
from pendulab.models.actuators.crank import CrankDrive
from pendulab.models.actuators.shared import ActuatorSet

import pendulab
from pendulab.backend import initial_vector, resolve_options
from pendulab.scenario import Scenario

from .options import OPTIONS, spec_options

RIG_XML = Path(__file__).with_name("rig.xml")

#: default cable/link/drive constraint impedance (docs/engines.md: stiff, not below the clamp)
SOLIMP = (0.99, 0.9999, 0.001)
#: plane of the crank drive behind the rig plane (m, world y)
DRIVE_DEPTH = 0.08
#: rotational inertia (kg m^2) added to the crank hinge: the servo is a stiff, heavy drive
CRANK_ARMATURE = 1000.0
#: inertia (kg) added to the slider joint in sine mode: the computed force tracks X0(t)
SLIDER_ARMATURE = 1000.0
#: activation margin of the cable limit (m); shifts the taut length by as much
CABLE_MARGIN = 1e-9
#: vertical field of view of the fixed camera (degrees)
CAMERA_FOVY = 45.0


@dataclass(frozen=True)
class CameraView:
    """The fixed camera ``front``: looks along +y at the model point ``look_at`` (X, Y) in m
    from ``distance`` (m), vertical field of view ``fovy_deg`` (degrees)."""

    look_at: tuple[float, float]
    distance: float
    fovy_deg: float

    @property
    def world_pos(self) -> tuple[float, float, float]:
        return (self.look_at[0], -self.distance, -self.look_at[1])


@dataclass(frozen=True)
class InitialConfiguration:
    """World-frame model coordinates (m, m/s; Y down) of the bodies at the start."""

    t0: float
    X0: float
    X0_dot: float
    yM: float
    yM_dot: float
    r1: tuple[float, float]
    v1: tuple[float, float]
    r2: tuple[float, float]
    v2: tuple[float, float]
    alpha: float = 0.0
    alpha_dot: float = 0.0
    rod_rate: float = 0.0


def to_world(X: float, Y: float, depth: float = 0.0) -> list[float]:
    """Model (X, Y) (m, Y down) -> MuJoCo world (x, y, z) (m, z up)."""
    return [float(X), float(depth), float(-Y)]


def initial_configuration(scenario: Scenario, y0: np.ndarray | None = None,
                          t0: float | None = None) -> InitialConfiguration:
    """Positions and velocities of every body for the 8-vector ``y0`` at time ``t0`` (s)."""
    r = scenario.rig
    t0 = scenario.simulation.t_start if t0 is None else float(t0)
    y = initial_vector(scenario, y0)
    X0, X0d, _ = ActuatorSet.from_scenario(scenario).excitation(t0)
    pos = geometry.positions(y[:4], X0, r.s, r.Ln, r.l20)
    vel = geometry.velocities(y[:4], y[4:], X0d, r.l20)
    alpha = alpha_dot = rod_rate = 0.0
    if scenario.excitation.kind == "crank":
        cd = CrankDrive.from_scenario(scenario)
        al, ald, _ = cd.servo_state(t0)
        alpha, alpha_dot = float(al), float(ald)
        beta = float(cd.rod_angle(al, X0 + cd.x_mid))
        # rod angle rate from the closure: pin velocity minus slider velocity is normal to the rod
        a, b = cd.crank, cd.rod
        vpx, vpy = -a * math.cos(alpha) * alpha_dot, -a * math.sin(alpha) * alpha_dot
        # d/dt (pin - slider) = b beta' (-sin beta, cos beta)
        dx, dy = vpx - X0d, vpy
        beta_dot = -dx * math.sin(beta) + dy * math.cos(beta)
        beta_dot /= b
        rod_rate = _rod_hinge_rate(alpha, alpha_dot, beta, beta_dot)
    return InitialConfiguration(
        t0=t0, X0=float(X0), X0_dot=float(X0d),
        yM=float(pos.yM), yM_dot=float(vel["vyM"]),
        r1=(float(pos.x1), float(pos.y1)), v1=(float(vel["vx1"]), float(vel["vy1"])),
        r2=(float(pos.x2), float(pos.y2)), v2=(float(vel["vx2"]), float(vel["vy2"])),
        alpha=alpha, alpha_dot=alpha_dot, rod_rate=rod_rate)


def _rod_hinge_rate(alpha: float, alpha_dot: float, beta: float, beta_dot: float) -> float:
    """Rate (rad/s) of the rod hinge (relative to the crank, about world +y).

    A rotation by psi about world +y turns +x into (cos psi, -sin psi) in world (x, z), which
    is the model-frame direction (cos psi, sin psi) (Y = -z): a world angle about +y equals a
    model-frame angle. The crank direction pin - axis = a (-sin alpha, cos alpha) (model) has
    angle alpha + pi/2, the rod direction pin - slider has angle beta (eq. 22); the hinge
    measures the rod relative to the crank, so its rate is beta' - alpha'.
    """
    return float(beta_dot - alpha_dot)


def pendulum_extent(scenario: Scenario) -> tuple[float, float, float]:
    """(x_min, x_max, y_max) (m) that m1 and m2 reach over the scenario's run, from a quick
    reference simulation (cached), so a video frames the whole motion, not only the start;
    the initial reach when the reference cannot run the scenario."""
    key = scenario.hash
    if key not in _EXTENTS:
        r, i = scenario.rig, scenario.initial
        reach = i.l1 + (r.l20 + max(i.l2, 0.0) if r.connection != "none" else 0.0)
        ext = (-reach, reach, reach)
        try:
            sc = scenario.replace(**{"simulation.dt_output": 0.01, "simulation.rtol": 1e-6,
                                     "simulation.atol": 1e-6})
            ds = pendulab.simulate(sc, backend="reference")
            xs = np.concatenate([ds["x1"].values, ds["x2"].values])
            ys = np.concatenate([ds["y1"].values, ds["y2"].values])
            ext = (min(ext[0], float(xs.min())), max(ext[1], float(xs.max())),
                   max(ext[2], float(ys.max())))
        except Exception:  # framing is cosmetic: never let it break a model build
            pass
        _EXTENTS.clear()
        _EXTENTS[key] = ext
    return _EXTENTS[key]


_EXTENTS: dict[str, tuple[float, float, float]] = {}


def camera_view(scenario: Scenario, aspect: float = 4.0 / 3.0,
                whole_run: bool = False) -> CameraView:
    """A camera that frames O1, the slider's stroke and the pendulum's reach (m): at the
    start, or (``whole_run``, for videos) over the whole run."""
    r = scenario.rig
    i = scenario.initial
    reach = i.l1 + (r.l20 + max(i.l2, 0.0) if r.connection != "none" else 0.0)
    stroke = abs(scenario.excitation.f0)
    x_min, x_max, y_max = pendulum_extent(scenario) if whole_run else (-reach, reach, reach)
    x_lo = min(-r.s, x_min) - 0.15
    x_hi = max(stroke, 0.0, x_max) + 0.15
    y_lo, y_hi = -0.15, y_max + 0.15
    half_h = 0.5 * max(y_hi - y_lo, (x_hi - x_lo) / aspect)
    dist = half_h / math.tan(math.radians(CAMERA_FOVY) / 2)
    return CameraView(((x_lo + x_hi) / 2, (y_lo + y_hi) / 2), dist, CAMERA_FOVY)


def build_spec(scenario: Scenario, *, timestep: float = 1e-4, integrator: str = "RK4",
               solref: tuple[float, float] | None = None,
               solimp: tuple[float, float, float] = SOLIMP,
               initial_state=None, t0: float | None = None,
               offscreen: tuple[int, int] | None = None,
               aspect: float = 4.0 / 3.0) -> mujoco.MjSpec:
    """The scenario's rig as an :class:`mujoco.MjSpec` (not compiled).

    ``solref`` = (time constant s, damping ratio) of the cable limit, the rope link and the
    crank closure; default (5 timestep, 1), the docs/engines.md recipe. ``offscreen`` = (width,
    height) px raises the off-screen buffer for rendering.
    """
    r = scenario.rig
    ex = scenario.excitation
    if solref is None:
        solref = (5.0 * timestep, 1.0)
    spec = mujoco.MjSpec.from_file(str(RIG_XML))
    spec.modelname = f"pendulab_{scenario.full_name}".replace(":", "_")
    spec.option.timestep = float(timestep)
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    spec.option.gravity = [0.0, 0.0, -float(r.g)]
    ic = initial_configuration(scenario, initial_state, t0)

    # fixed pulley, frame and coils follow s, Ln and the [coils] table
    spec.site("O1").pos = to_world(-r.s, 0.0)
    spec.geom("pulley_O1").pos = to_world(-r.s, 0.0, 0.03)
    spec.geom("pulley_O1_axle").fromto = [-r.s, 0.03, 0.0, -r.s, 0.1, 0.06]
    left = -r.s - 0.3
    right = max(0.5, abs(ex.f0) + 0.4)
    depth_y = max(1.0, ic.yM + 0.2, r.l20 + ic.r1[1] + 0.3)
    spec.geom("frame_beam").pos = [(left + right) / 2, 0.1, 0.06]
    spec.geom("frame_beam").size = [(right - left) / 2, 0.02, 0.02]
    for name, x in (("frame_post_left", left), ("frame_post_right", right)):
        g = spec.geom(name)
        g.pos = [x, 0.1, 0.08 - depth_y / 2]
        g.size = [0.02, 0.02, depth_y / 2]
    spec.geom("slider_rail").size = [max(0.35, abs(ex.f0) + 0.2), 0.012, 0.008]
    co = scenario.coils
    for name, sign in (("coil_upper", -1.0), ("coil_lower", 1.0)):
        g = spec.geom(name)
        g.pos = to_world(-r.s, co.center + sign * co.distance / 2, 0.04)
        g.size = [co.coil.outer_radius, co.coil.length / 2, 0.0]
    mag = co.magnet
    spec.geom("M_plunger").size = [mag.outer_diameter / 2, mag.length / 2, 0.0]

    # bodies at their initial positions: every joint starts at qpos = 0
    spec.body("M").pos = to_world(-r.s, ic.yM)
    spec.body("M").mass = float(r.M)
    spec.body("slider").pos = to_world(ic.X0, 0.0)
    spec.body("m1").pos = to_world(*ic.r1)
    spec.body("m1").mass = float(r.m1)

    cable = spec.tendon("cable")
    cable.range = [0.0, float(r.Ln)]
    cable.solref_limit = [float(solref[0]), float(solref[1])]
    cable.solimp_limit = [float(v) for v in solimp] + [0.5, 2.0]
    # the bodies start with the cable at exactly Ln: a 1 nm margin keeps that first taut state
    # in the limit rows instead of leaving it to the rounding of the tendon length
    cable.margin = CABLE_MARGIN

    link = spec.tendon("link")
    if r.connection == "none":
        spec.delete(link)
        spec.delete(spec.body("m2"))
    else:
        spec.body("m2").pos = to_world(*ic.r2)
        spec.body("m2").mass = float(r.m2)
        if r.connection == "spring":
            # 4.x: stiffness/damping are polynomial coefficients, springlength a dead band
            link.stiffness = [float(r.k), 0.0, 0.0]
            link.damping = [float(r.c), 0.0, 0.0]
            link.springlength = [float(r.l20), float(r.l20)]
        else:
            # a rope of length l20: tension-only, as stiff as the cable
            link.stiffness = [0.0, 0.0, 0.0]
            link.damping = [0.0, 0.0, 0.0]
            link.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            link.range = [0.0, float(r.l20)]
            link.solref_limit = [float(solref[0]), float(solref[1])]
            link.solimp_limit = [float(v) for v in solimp] + [0.5, 2.0]

    qvel_key: dict[str, float] = {
        "M_z": -ic.yM_dot, "m1_x": ic.v1[0], "m1_z": -ic.v1[1], "slider_x": ic.X0_dot,
    }
    if r.connection != "none":
        qvel_key.update({"m2_x": ic.v2[0], "m2_z": -ic.v2[1]})

    if ex.kind == "crank":
        _place_crank(spec, scenario, ic, solref, solimp)
        qvel_key.update({"crank_angle": ic.alpha_dot, "rod_pin": ic.rod_rate})
        # the slider is carried by the rod: no added inertia on its rail
        spec.joint("slider_x").armature = 0.0
    else:
        spec.delete(spec.equality("rod_slider"))
        spec.delete(spec.body("crank"))
        spec.joint("slider_x").armature = SLIDER_ARMATURE

    view = camera_view(scenario, aspect, whole_run=offscreen is not None)
    cam = spec.camera("front")
    cam.pos = list(view.world_pos)
    cam.fovy = view.fovy_deg
    wide = spec.camera("wide")
    wide.pos = [view.look_at[0], -2.0 * view.distance, -max(view.look_at[1], ic.yM / 2)]
    wide.fovy = view.fovy_deg

    if offscreen is not None:
        spec.visual.global_.offwidth = max(int(offscreen[0]), 64)
        spec.visual.global_.offheight = max(int(offscreen[1]), 64)

    # keyframe "initial": qpos = 0 (bodies are placed), initial velocities, at t0
    model = compile_spec(spec)
    qvel = np.zeros(model.nv)
    for name, v in qvel_key.items():
        qvel[model.jnt_dofadr[model.joint(name).id]] = v
    key = spec.add_key()
    key.name = "initial"
    key.time = ic.t0
    key.qpos = model.qpos0.tolist()
    key.qvel = qvel.tolist()
    return spec


def _place_crank(spec: mujoco.MjSpec, scenario: Scenario, ic: InitialConfiguration,
                 solref, solimp) -> None:
    """Crank, rod and closure at the initial servo angle (crank frame shifted so y2 = 0)."""
    cd = CrankDrive.from_scenario(scenario)
    a, b = cd.crank, cd.rod
    al = ic.alpha
    # model frame: servo axis at (x0 - x_mid, y0 - y2) so the rail is the slider line Y = 0
    ax, ay = cd.x0 - cd.x_mid, cd.y0 - cd.y2
    body = spec.body("crank")
    body.pos = to_world(ax, ay, DRIVE_DEPTH)
    j = spec.joint("crank_angle")
    j.ref = float(al)
    j.armature = CRANK_ARMATURE
    pin = [-a * math.sin(al), 0.0, -a * math.cos(al)]  # world offset from the axis
    spec.geom("crank_arm").fromto = [0.0, 0.0, 0.0, *pin]
    rod = spec.body("rod")
    rod.pos = pin
    axis_w = to_world(ax, ay, DRIVE_DEPTH)
    pin_w = [axis_w[0] + pin[0], DRIVE_DEPTH, axis_w[2] + pin[2]]
    tip = [ic.X0 - pin_w[0], 0.0, 0.0 - pin_w[2]]
    length = math.hypot(tip[0], tip[2])
    if abs(length - b) > 1e-9 * max(1.0, b):
        raise AssertionError(f"crank closure off by {length - b:.3g} m at the start")
    spec.geom("rod_bar").fromto = [0.0, 0.0, 0.0, *tip]
    spec.site("rod_tip").pos = tip
    spec.site("slider_pin").pos = [0.0, DRIVE_DEPTH, 0.0]
    eq = spec.equality("rod_slider")
    eq.solref = [float(solref[0]), float(solref[1])]
    eq.solimp = [float(v) for v in solimp] + [0.5, 2.0]


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """``spec.compile()`` with the process-global control callback unset: compiling runs
    the model's forward dynamics once, which would call whatever callback is installed."""
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(None)
    try:
        return spec.compile()
    finally:
        mujoco.set_mjcb_control(previous)


def _num(values) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def full_precision_xml(spec: mujoco.MjSpec) -> str:
    """``spec.to_xml()`` with the physically relevant numbers at full double precision.

    MuJoCo's writer keeps 6 significant digits, which would start the exported rig with its
    cable 5e-7 m off Ln; body and site positions, masses, joint references, tendon
    parameters and the keyframe are rewritten with ``repr`` precision.
    """
    import xml.etree.ElementTree as ET

    root = ET.fromstring(spec.to_xml())
    for el in root.iter("body"):
        b = spec.body(el.get("name", ""))
        if b is None:
            continue
        el.set("pos", _num(b.pos))
        inertial = el.find("inertial")
        if inertial is not None:
            inertial.set("mass", _num(b.mass))
    for el in root.iter("site"):
        if el.get("name") and spec.site(el.get("name")) is not None:
            el.set("pos", _num(spec.site(el.get("name")).pos))
    for el in root.iter("joint"):
        j = spec.joint(el.get("name", ""))
        if j is not None and j.ref != 0.0:
            el.set("ref", _num(j.ref))
    for el in root.iter("spatial"):
        t = spec.tendon(el.get("name", ""))
        if t is None:
            continue
        if el.get("range") is not None:
            el.set("range", _num(t.range))
        if t.stiffness[0] != 0.0:
            el.set("stiffness", _num(t.stiffness[0]))
            el.set("damping", _num(t.damping[0]))
            el.set("springlength", _num(t.springlength))
        el.set("solreflimit", _num(t.solref_limit))
    for el in root.iter("key"):
        k = spec.key(el.get("name", ""))
        if k is not None:
            el.set("time", _num(k.time))
            el.set("qvel", _num(k.qvel))
    opt = root.find("option")
    if opt is not None:
        opt.set("timestep", _num(spec.option.timestep))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode")


def export_mjcf(scenario: Scenario, path: str | Path) -> Path:
    """Write the scenario's parameterised rig as a stand-alone MJCF file (atomically)."""
    from pendulab.output import write_text_atomic

    opts = resolve_options(scenario, "mujoco", OPTIONS)
    spec = build_spec(scenario, **spec_options(opts))
    xml = full_precision_xml(spec)
    header = (f"<!-- pendulab scenario {scenario.full_name} (hash {scenario.hash}); "
              f"model frame Y down = world -z; keyframe 'initial' holds the start state -->\n")
    return write_text_atomic(path, header + xml)
