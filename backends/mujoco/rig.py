"""Build the MuJoCo model of one scenario from ``rig.xml`` through :class:`mujoco.MjSpec`.

``rig.xml`` is the template (every element named); :func:`build_spec` sets the scenario's
masses, geometry, cable length, link and drive on it, places each body at its initial
position (so every joint starts at qpos = 0 and ``d.xpos`` is the world position), frames the
fixed camera ``front`` and adds a keyframe ``initial`` with the initial velocities, so that an
exported file opens in MuJoCo's viewer in the scenario's starting state.

Frames: world x = model X, world z = -model Y, rig in the plane y = 0 (see ``rig.xml``).
"""

from __future__ import annotations

import functools
import math
import textwrap
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

import pendulab
from pendulab.backend import initial_vector, resolve_options
from pendulab.models import geometry
from pendulab.models.actuators.crank import CrankDrive
from pendulab.models.actuators.shared import ActuatorSet
from pendulab.rig_colors import PULLEY_RADIUS, rgb01, sphere_radius, tint01
from pendulab.scenario import Scenario

from .options import OPTIONS, spec_options

RIG_XML = Path(__file__).with_name("rig.xml")

#: default cable/link/drive constraint impedance (docs/engines.md: stiff, not below the clamp)
SOLIMP = (0.99, 0.9999, 0.001)
#: plane of the crank drive behind the rig plane (m, world y)
DRIVE_DEPTH = 0.08
#: rotational inertia (kg m^2) added to the crank hinge: the servo is a stiff, heavy drive
CRANK_ARMATURE = 1000.0
#: inertia (kg) of the exported slider joint, under its position servo (export_spec)
SLIDER_ARMATURE = 1000.0
#: inertia (kg) of the slider joint in sine and none mode: the slider is MuJoCo's own
#: undamped joint spring at the forcing frequency, so it is a harmonic oscillator that moves
#: as X0(t) = f0 sin(omega t + theta) from its initial state without any callback. The cable's
#: pull (|F| <~ 30 N) displaces it by about F t / (2 A omega) at most: measured 4e-11 m after
#: 5 s on engine_agreement (tests/test_mujoco.py). 1e11 and above stall the constraint
#: solver at single samples (cable tension off by 3e-3 ... 0.1 N)
SLIDER_OSCILLATOR_ARMATURE = 1.0e10
#: activation margin of the cable limit (m); shifts the taut length by as much
CABLE_MARGIN = 1e-9
#: vertical field of view of the fixed cameras (degrees)
CAMERA_FOVY = 45.0
#: smallest drawn marker radius (px in the camera ``front``): large enough for sub-pixel
#: tracking through H.264 at any framing (the rig is metres tall, the masses centimetres)
MARKER_MIN_PX = 7.0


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


@dataclass(frozen=True)
class RunExtent:
    """Model-frame reach (m, Y down) of the moving bodies over a run: m1 and m2 in x
    (``x_min``, ``x_max``) and depth (``y_max``), the counterweight's depth range
    (``yM_min``, ``yM_max``)."""

    x_min: float
    x_max: float
    y_max: float
    yM_min: float
    yM_max: float


def _initial_extent(scenario: Scenario) -> RunExtent:
    r, i = scenario.rig, scenario.initial
    reach = i.l1 + (r.l20 + max(i.l2, 0.0) if r.connection != "none" else 0.0)
    yM = initial_configuration(scenario).yM
    return RunExtent(-reach, reach, reach, yM, yM)


def run_extent(scenario: Scenario) -> RunExtent:
    """The reach of m1, m2 and M over the scenario's run, from a quick reference simulation
    (cached), so a video frames the whole motion, not only the start; the pendulum's largest
    possible initial reach when the reference cannot run the scenario."""
    key = scenario.hash
    if key not in _EXTENTS:
        try:
            sc = scenario.replace(**{"simulation.dt_output": 0.01, "simulation.rtol": 1e-6,
                                     "simulation.atol": 1e-6})
            ds = pendulab.simulate(sc, backend="reference")
            xs = np.concatenate([ds["x1"].values, ds["x2"].values])
            ys = np.concatenate([ds["y1"].values, ds["y2"].values])
            yM = ds["yM"].values
            ext = RunExtent(float(np.nanmin(xs)), float(np.nanmax(xs)), float(np.nanmax(ys)),
                            float(np.nanmin(yM)), float(np.nanmax(yM)))
        except Exception:  # framing is cosmetic: never let it break a model build
            ext = _initial_extent(scenario)
        _EXTENTS.clear()
        _EXTENTS[key] = ext
    return _EXTENTS[key]


_EXTENTS: dict[str, RunExtent] = {}


@dataclass(frozen=True)
class RigSizes:
    """Drawn sizes (m) of the rig's parts: sphere radii of the masses (steel,
    :data:`pendulab.rig_colors.MASS_DENSITY`), the stand (posts at ``left`` / ``right``,
    down to ``depth``), the counterweight's sphere below its plunger (``M_drop``)."""

    r_m1: float
    r_m2: float
    r_M: float
    M_drop: float
    left: float
    right: float
    depth: float


def rig_sizes(scenario: Scenario, ext: RunExtent) -> RigSizes:
    """The drawn sizes of the rig for the motion ``ext``: the stand encloses the coils, the
    counterweight's lowest point and the pendulum's deepest one."""
    r, co = scenario.rig, scenario.coils
    r_m1, r_m2, r_M = (sphere_radius(v) for v in (r.m1, r.m2, r.M))
    drop = co.magnet.length / 2 + r_M
    coil_bottom = co.center + co.distance / 2 + co.coil.length / 2
    depth = max(1.0, ext.yM_max + drop + r_M + 0.1, coil_bottom + 0.1, ext.y_max + r_m2 + 0.15)
    left = -r.s - 0.3
    right = max(0.5, abs(scenario.excitation.f0) + 0.4, ext.x_max + r_m2 + 0.1)
    return RigSizes(r_m1, r_m2, r_M, drop, left, right, depth)


def _fit(box: tuple[float, float, float, float], aspect: float) -> CameraView:
    """A perpendicular camera that frames the model-frame box (x_lo, x_hi, y_lo, y_hi) (m)."""
    x_lo, x_hi, y_lo, y_hi = box
    half_h = 0.5 * max(y_hi - y_lo, (x_hi - x_lo) / aspect)
    dist = half_h / math.tan(math.radians(CAMERA_FOVY) / 2)
    return CameraView(((x_lo + x_hi) / 2, (y_lo + y_hi) / 2), dist, CAMERA_FOVY)


def _rig_box(scenario: Scenario, ext: RunExtent) -> tuple[float, float, float, float]:
    """Model-frame box (x_lo, x_hi, y_lo, y_hi) (m) of the whole rig with a 4 % margin."""
    sz = rig_sizes(scenario, ext)
    pad = 0.04 * (sz.depth + 0.1)
    return (sz.left - 0.02 - pad, sz.right + 0.02 + pad, -0.1 - pad, sz.depth + 0.04 + pad)


@dataclass(frozen=True)
class Inset:
    """A close-up drawn into the video frame: camera ``camera`` in the pixel rectangle
    (left, top, width, height) (px, top-left origin), captioned ``label``."""

    camera: str
    rect: tuple[int, int, int, int]
    label: str
    view: CameraView


@dataclass(frozen=True)
class VideoLayout:
    """The camera ``front`` (whole rig) and the close-ups beside it in a W x H px frame."""

    front: CameraView
    insets: tuple[Inset, ...]


#: share of the frame's width the close-ups need before they are drawn
INSET_MIN_SHARE = 0.25


def video_layout(scenario: Scenario, size: tuple[int, int] | None = None,
                 ext: RunExtent | None = None, aspect: float = 4.0 / 3.0) -> VideoLayout:
    """Where the rig and its close-ups go in a frame of ``size`` (W, H) px.

    The camera ``front`` frames the whole rig over the motion ``ext``. The rig is tall and
    narrow: in a wide frame it is drawn at the left and the free right part holds two
    close-ups, the pendulum (camera ``pendulum``) above the counterweight in its coils (camera
    ``coils``), so that the centimetre parts are visible next to the metre-tall whole.
    """
    ext = _initial_extent(scenario) if ext is None else ext
    box = _rig_box(scenario, ext)
    if size is None:
        return VideoLayout(_fit(box, aspect), ())
    width, height = (int(v) for v in size)
    aspect = width / height
    x_lo, x_hi, y_lo, y_hi = box
    free = 1.0 - (x_hi - x_lo) / ((y_hi - y_lo) * aspect)
    if free < INSET_MIN_SHARE:
        return VideoLayout(_fit(box, aspect), ())
    # the rig against the left edge: widen the box to the right by the free share
    span_x = (y_hi - y_lo) * aspect
    front = _fit((x_lo, x_lo + span_x, y_lo, y_hi), aspect)
    gap = max(4, int(0.015 * width))
    left = int(width * (1.0 - free)) + gap
    w_in = width - left - gap
    # the pendulum's metre of motion gets more of the height than M's decimetres
    h_pend = int(0.6 * (height - 3 * gap))
    h_coil = height - 3 * gap - h_pend
    pend = _fit(_pendulum_box(scenario, ext), w_in / h_pend)
    coils = _fit(_coils_box(scenario, ext), w_in / h_coil)
    scale = front.distance
    return VideoLayout(front, (
        Inset("pendulum", (left, gap, w_in, h_pend),
              f"pendulum  x{scale / pend.distance:.1f}", pend),
        Inset("coils", (left, 2 * gap + h_pend, w_in, h_coil),
              f"M and coils  x{scale / coils.distance:.1f}", coils)))


def rig_view(scenario: Scenario, aspect: float = 4.0 / 3.0,
             ext: RunExtent | None = None) -> CameraView:
    """The camera ``front`` alone: the whole rig (stand, rail, pulleys, coils, M, m1, m2)
    over the motion ``ext`` (default: the initial reach), centred, with a 4 % margin."""
    ext = _initial_extent(scenario) if ext is None else ext
    return _fit(_rig_box(scenario, ext), aspect)


def _coils_box(scenario: Scenario, ext: RunExtent) -> tuple[float, float, float, float]:
    """M's travel (plunger and sphere) and both coils (m), with 3 cm around."""
    r, co = scenario.rig, scenario.coils
    sz = rig_sizes(scenario, ext)
    top = min(ext.yM_min - 0.02, co.center - co.distance / 2 - co.coil.length / 2) - 0.03
    bottom = max(ext.yM_max + sz.M_drop + sz.r_M,
                 co.center + co.distance / 2 + co.coil.length / 2) + 0.03
    half_w = max(co.coil.outer_radius, sz.r_M) + 0.05
    return (-r.s - half_w, -r.s + half_w, top, bottom)


def _pendulum_box(scenario: Scenario, ext: RunExtent) -> tuple[float, float, float, float]:
    """The slider's stroke and the pendulum's reach (m), with 0.1 m around."""
    stroke = abs(scenario.excitation.f0)
    return (min(-stroke, ext.x_min) - 0.1, max(stroke, ext.x_max) + 0.1, -0.1,
            ext.y_max + 0.1)


def camera_view(scenario: Scenario, aspect: float = 4.0 / 3.0,
                whole_run: bool = False) -> CameraView:
    """The camera ``pendulum`` in a frame of its own: the slider's stroke and the
    pendulum's reach (m), at the start or (``whole_run``, for videos) over the whole run."""
    ext = run_extent(scenario) if whole_run else _initial_extent(scenario)
    return _fit(_pendulum_box(scenario, ext), aspect)


def _three_quarter_camera(spec: mujoco.MjSpec, view: CameraView, yaw_deg: float = 28.0,
                          pitch_deg: float = 12.0) -> None:
    """Place the camera ``wide``: looks at the centre of ``view`` from the front left and
    above (yaw, pitch in degrees), far enough to keep the frame of ``view`` in the image."""
    ya, pa = math.radians(yaw_deg), math.radians(pitch_deg)
    forward = np.array([math.sin(ya) * math.cos(pa), math.cos(ya) * math.cos(pa),
                        -math.sin(pa)])
    right = np.array([math.cos(ya), -math.sin(ya), 0.0])
    up = np.cross(-forward, right)
    target = np.array(to_world(*view.look_at))
    cam = spec.camera("wide")
    cam.pos = (target - 1.05 * view.distance * forward).tolist()
    cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    cam.alt.xyaxes = [*right.tolist(), *up.tolist()]
    cam.fovy = view.fovy_deg


def _dress(spec: mujoco.MjSpec, scenario: Scenario, ext: RunExtent, view: CameraView,
           height_px: int | None) -> None:
    """Visual-only parts: colours from :mod:`pendulab.rig_colors`, the masses as steel
    spheres, the stand and backdrop around the motion ``ext``, markers and lines that stay
    visible at the pixel scale of the camera ``front`` (``height_px`` rows; None: no video).
    No geom here has mass or collides (the bodies carry explicit inertials), so the dynamics
    are unchanged."""
    for name, part in (("steel", "steel"), ("frame", "frame"), ("copper", "copper"),
                       ("marker_slider", "slider"), ("marker_m1", "m1"), ("marker_m2", "m2"),
                       ("marker_M", "M")):
        spec.material(name).rgba = list(rgb01(part))
    for part in ("slider", "m1", "m2", "M"):
        spec.material(f"bob_{part}").rgba = list(tint01(part))
    sz = rig_sizes(scenario, ext)
    r = scenario.rig
    mpp = (2 * view.distance * math.tan(math.radians(view.fovy_deg) / 2) / height_px
           if height_px else 0.0)
    # markers: the paper's coloured balls on the masses, never smaller than MARKER_MIN_PX so
    # the tracker finds them at any framing
    marker_min = MARKER_MIN_PX * mpp
    for body, radius in (("m1", sz.r_m1), ("m2", sz.r_m2)):
        if spec.body(body) is None:
            continue
        spec.geom(f"{body}_bob").size = [radius, 0.0, 0.0]
        spec.geom(f"{body}_marker").size = [max(1.08 * radius, marker_min), 0.0, 0.0]
    spec.geom("slider_marker").size = [max(0.02, marker_min), 0.0, 0.0]
    spec.geom("M_bob").size = [sz.r_M, 0.0, 0.0]
    spec.geom("M_bob").pos = [0.0, 0.0, -sz.M_drop]
    spec.geom("M_marker").size = [1.08 * sz.r_M, 0.0, 0.0]
    spec.geom("M_marker").pos = [0.0, 0.0, -sz.M_drop]
    spec.geom("M_hanger").fromto = [0.0, 0.0, 0.0, 0.0, 0.0, -sz.M_drop]
    for name in ("pulley_O1", "pulley_O2"):
        spec.geom(name).size = [PULLEY_RADIUS, 0.008, 0.0]
    spec.geom("M_guide").fromto = [-r.s, 0.04, -PULLEY_RADIUS, -r.s, 0.04, -sz.depth]
    spec.geom("frame_beam").pos = [(sz.left + sz.right) / 2, 0.1, 0.06]
    spec.geom("frame_beam").size = [(sz.right - sz.left) / 2, 0.02, 0.02]
    for name, x in (("frame_post_left", sz.left), ("frame_post_right", sz.right)):
        g = spec.geom(name)
        g.pos = [x, 0.1, 0.08 - sz.depth / 2]
        g.size = [0.02, 0.02, sz.depth / 2]
    spec.geom("floor_slab").pos = [(sz.left + sz.right) / 2, 0.1, -sz.depth - 0.02]
    spec.geom("floor_slab").size = [(sz.right - sz.left) / 2 + 0.08, 0.12, 0.02]
    spec.geom("backdrop").pos = [(sz.left + sz.right) / 2, 0.3, -sz.depth / 2]
    spec.geom("backdrop").size = [3.0 * (sz.right - sz.left) + 2.0, 1.5 * sz.depth + 1.0, 0.1]
    line = max(0.002, 0.6 * mpp)  # tendon radius: at least 1.2 px wide
    for name in ("cable", "link"):
        t = spec.tendon(name)
        if t is not None:
            t.width = line


def build_spec(scenario: Scenario, *, timestep: float = 1e-4, integrator: str = "RK4",
               solref: tuple[float, float] | None = None,
               link_solref: tuple[float, float] | None = None,
               solimp: tuple[float, float, float] = SOLIMP,
               initial_state=None, t0: float | None = None,
               offscreen: tuple[int, int] | None = None,
               aspect: float = 4.0 / 3.0, physics_only: bool = False,
               keyframe: bool = True) -> mujoco.MjSpec:
    """The scenario's rig as an :class:`mujoco.MjSpec` (not compiled).

    ``solref`` = (time constant s, damping ratio) of the cable limit, the rope link and the
    crank closure; default (5 timestep, 1), the docs/engines.md recipe; ``link_solref`` that
    of the m1-m2 rope (connection "cable"), default (2 timestep, 1): its stretch under the
    link's tension is the rope's error against the reference's rigid link. ``offscreen`` =
    (width, height) px raises the off-screen buffer for rendering. ``physics_only``: without
    what only draws (geoms, cameras, lights; nothing collides and the bodies carry explicit
    inertials, so the dynamics is the same). ``keyframe``: add the keyframe "initial" (it
    costs a compile; :func:`initial_qvel` gives a run its velocities without one).
    """
    r = scenario.rig
    ex = scenario.excitation
    if solref is None:
        solref = (5.0 * timestep, 1.0)
    if link_solref is None:
        link_solref = (2.0 * timestep, 1.0)
    spec = _physics_template().copy() if physics_only else mujoco.MjSpec.from_file(str(RIG_XML))
    spec.modelname = f"pendulab_{scenario.full_name}".replace(":", "_")
    spec.option.timestep = float(timestep)
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    spec.option.gravity = [0.0, 0.0, -float(r.g)]
    ic = initial_configuration(scenario, initial_state, t0)

    # fixed pulley, frame and coils follow s, Ln and the [coils] table
    spec.site("O1").pos = to_world(-r.s, 0.0)
    if not physics_only:
        spec.geom("pulley_O1").pos = to_world(-r.s, 0.0, 0.03)
        spec.geom("pulley_O1_axle").fromto = [-r.s, 0.03, 0.0, -r.s, 0.1, 0.06]
        spec.geom("slider_rail").size = [rail_half_length(scenario), 0.012, 0.008]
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
            link.solref_limit = [float(link_solref[0]), float(link_solref[1])]
            link.solimp_limit = [float(v) for v in solimp] + [0.5, 2.0]

    # the cable's tendon limit alone is one constraint row, whose dual problem PGS's first
    # sweep solves exactly (f = max(0, -b / (A + R))): ~14 % of a step cheaper than Newton's
    # primal iteration, the same forces to round-off. The rope's and the crank closure's rows
    # are coupled to it, where PGS converges slowly: Newton.
    one_row = r.connection != "cable" and ex.kind != "crank"
    spec.option.solver = mujoco.mjtSolver.mjSOL_PGS if one_row else mujoco.mjtSolver.mjSOL_NEWTON
    if ex.kind == "crank":
        _place_crank(spec, scenario, ic, solref, solimp, physics_only)
        # the slider is carried by the rod: no added inertia on its rail
        spec.joint("slider_x").armature = 0.0
    else:
        spec.delete(spec.equality("rod_slider"))
        spec.delete(spec.body("crank"))
        _slider_oscillator(spec, scenario, ic)
    if not physics_only:
        _place_visuals(spec, scenario, offscreen, aspect)
    if keyframe:
        # keyframe "initial": qpos = 0 (bodies are placed), initial velocities, at t0
        model = compile_spec(spec)
        key = spec.add_key()
        key.name = "initial"
        key.time = ic.t0
        key.qpos = model.qpos0.tolist()
        key.qvel = initial_qvel(model, scenario, ic).tolist()
    return spec


def initial_qvel(model: mujoco.MjModel, scenario: Scenario,
                 ic: InitialConfiguration) -> np.ndarray:
    """The joint velocities (m/s, rad/s) of ``model`` at the initial configuration ``ic``
    (the model built by :func:`build_spec` from the same state; qpos = qpos0 there)."""
    qvel_key: dict[str, float] = {
        "M_z": -ic.yM_dot, "m1_x": ic.v1[0], "m1_z": -ic.v1[1], "slider_x": ic.X0_dot,
    }
    if scenario.rig.connection != "none":
        qvel_key.update({"m2_x": ic.v2[0], "m2_z": -ic.v2[1]})
    if scenario.excitation.kind == "crank":
        qvel_key.update({"crank_angle": ic.alpha_dot, "rod_pin": ic.rod_rate})
    qvel = np.zeros(model.nv)
    for name, v in qvel_key.items():
        qvel[model.jnt_dofadr[model.joint(name).id]] = v
    return qvel


@functools.cache
def _physics_template() -> mujoco.MjSpec:
    """``rig.xml`` without what only draws (geoms, cameras, lights), parsed once: a run's
    spec is a copy of it."""
    spec = mujoco.MjSpec.from_file(str(RIG_XML))
    for element in [*spec.geoms, *spec.cameras, *spec.lights]:
        spec.delete(element)
    return spec


def _place_visuals(spec: mujoco.MjSpec, scenario: Scenario,
                   offscreen: tuple[int, int] | None, aspect: float) -> None:
    """Cameras framed for the run, the dressing, the off-screen buffer."""
    video = offscreen is not None
    ext = run_extent(scenario) if video else _initial_extent(scenario)
    layout = video_layout(scenario, offscreen, ext, aspect)
    view = layout.front
    cam = spec.camera("front")
    cam.pos = list(view.world_pos)
    cam.fovy = view.fovy_deg
    # the close-ups framed for a frame of their own, then for their insets when drawn
    close = camera_view(scenario, aspect, whole_run=video)
    coils = _fit(_coils_box(scenario, ext), aspect)
    for name, v in [("pendulum", close), ("coils", coils)] + [
            (i.camera, i.view) for i in layout.insets]:
        spec.camera(name).pos = list(v.world_pos)
        spec.camera(name).fovy = v.fovy_deg
    _three_quarter_camera(spec, rig_view(scenario, aspect, ext))
    _dress(spec, scenario, ext, view, int(offscreen[1]) if video else None)

    if offscreen is not None:
        spec.visual.global_.offwidth = max(int(offscreen[0]), 64)
        spec.visual.global_.offheight = max(int(offscreen[1]), 64)


def _slider_oscillator(spec: mujoco.MjSpec, scenario: Scenario,
                      ic: InitialConfiguration) -> None:
    """The slider as a heavy undamped joint spring of natural frequency omega centred on
    X0 = 0 (sine mode), or a heavy free slide at rest (kind "none"): started at X0(t0),
    X0'(t0) (the keyframe), it follows the excitation exactly up to RK4's phase error and
    the cable's pull divided by SLIDER_OSCILLATOR_ARMATURE."""
    joint = spec.joint("slider_x")
    joint.armature = SLIDER_OSCILLATOR_ARMATURE
    ex = scenario.excitation
    if ex.kind == "sine":
        inertia = SLIDER_OSCILLATOR_ARMATURE + float(spec.body("slider").mass)
        joint.stiffness = [inertia * float(ex.omega) ** 2, 0.0, 0.0]
        # qpos 0 is the initial position X0(t0): the spring's centre X0 = 0 sits at -X0(t0)
        joint.springref = -float(ic.X0)


def _place_crank(spec: mujoco.MjSpec, scenario: Scenario, ic: InitialConfiguration,
                 solref, solimp, physics_only: bool = False) -> None:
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
    if not physics_only:
        spec.geom("crank_arm").fromto = [0.0, 0.0, 0.0, *pin]
    rod = spec.body("rod")
    rod.pos = pin
    axis_w = to_world(ax, ay, DRIVE_DEPTH)
    pin_w = [axis_w[0] + pin[0], DRIVE_DEPTH, axis_w[2] + pin[2]]
    tip = [ic.X0 - pin_w[0], 0.0, 0.0 - pin_w[2]]
    length = math.hypot(tip[0], tip[2])
    if abs(length - b) > 1e-9 * max(1.0, b):
        raise AssertionError(f"crank closure off by {length - b:.3g} m at the start")
    if not physics_only:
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


#: stiffness (N/m) and damping (N s/m) of the exported slider servo: with the 1000 kg
#: armature of the slider joint a critically damped 100 rad/s loop (10 ms), fast against the
#: forcing (omega ~ 8 rad/s)
SERVO_KP = 1.0e7
SERVO_KV = 2.0e5
#: the same loop for the exported crank servo (N m/rad, N m s/rad; 1000 kg m^2 armature)
CRANK_KP = 1.0e7
CRANK_KV = 2.0e5


def rail_half_length(scenario: Scenario) -> float:
    """Half length (m) of the slider rail as drawn: the stroke f0 plus 0.2 m, at least 0.35."""
    return max(0.35, abs(scenario.excitation.f0) + 0.2)


def _export_header(scenario: Scenario) -> str:
    ex, fr, co = scenario.excitation, scenario.friction, scenario.coils
    if ex.kind == "crank":
        drive = ("the actuator 'crank_servo' is a position servo on the crank angle; pendulab "
                 "sets its control each step to the servo angle alpha(t) of the crank drive "
                 f"(excitation.crank.mode = {ex.crank.mode!r}).")
    else:
        drive = ("the actuator 'slider_servo' is a position servo on the slider (kp "
                 f"{SERVO_KP:g} N/m, kv {SERVO_KV:g} N s/m); MuJoCo cannot evaluate a sine, so "
                 "pendulab sets its control each step to X0(t) = f0 sin(omega t + theta), "
                 f"f0 = {ex.f0:g} m, omega = {ex.omega:g} rad/s, theta = {ex.theta:g} rad "
                 "(pendulab itself runs the slider as a heavy joint spring of natural frequency "
                 "omega started on the sine, not by this servo).")
    friction = ("none in this scenario" if fr.model == "none" else
                f"model {fr.model!r}, mu = {list(fr.mu)}, d = {list(fr.d)} N s/m (pulleys O1, "
                "O2): forces on the bodies computed from the cable tension and speed each step")
    solenoid = (f"the coil pair centred {co.center:g} m below O1 at {co.current:g} A: a force "
                "on M computed from M's position and speed each step" if co.enabled
                else "none in this scenario (coils.enabled = false); the coils are drawn only")
    return "\n".join([
        f"pendulab scenario {scenario.full_name} (hash {scenario.hash}).",
        "Model frame Y down = world -z; the rig lies in the plane y = 0. Keyframe 'initial' "
        "holds the start state (positions, velocities, control).",
        "Stand-alone in MuJoCo (mujoco.viewer.launch_from_path(FILE), or the simulate app): "
        "the servo holds the drive at its control (the keyframe sets the start value) and the "
        "slide joint is limited to the rail, so the slider stays on it.",
        "What pendulab adds each step (absent here):",
        "  forcing law: " + drive,
        "  pulley friction: " + friction + ".",
        "  solenoid force: " + solenoid + ".",
    ])


def export_spec(scenario: Scenario) -> mujoco.MjSpec:
    """The scenario's rig as exported: the spec pendulab steps, plus what a stand-alone model
    needs (pendulab's backend never steps these): the slide joint limited to the rail, a
    position servo on the slider (or, with the crank drive, on the crank), and the keyframe's
    control at the start value of the forcing."""
    opts = resolve_options(scenario, "mujoco", OPTIONS)
    spec = build_spec(scenario, **spec_options(opts))
    ex = scenario.excitation
    half = rail_half_length(scenario)
    slider = spec.joint("slider_x")
    ic = initial_configuration(scenario)
    # qpos of the slider = its model X: the body sits at X0(t0), which is then the reference
    slider.ref = float(ic.X0)
    slider.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    slider.range = [-half, half]
    if ex.kind != "crank":
        # stand-alone, the servo drives the slider: no oscillator spring under it
        slider.armature = SLIDER_ARMATURE
        slider.stiffness = [0.0, 0.0, 0.0]
        slider.springref = 0.0
    act = spec.add_actuator()
    if ex.kind == "crank":
        act.name = "crank_servo"
        act.target = "crank_angle"
        act.set_to_position(kp=CRANK_KP, kv=CRANK_KV)
        start = float(ic.alpha)
    else:
        act.name = "slider_servo"
        act.target = "slider_x"
        act.set_to_position(kp=SERVO_KP, kv=SERVO_KV)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = [-half, half]
        start = float(ic.X0)
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    key = spec.key("initial")
    model = compile_spec(spec)
    qpos = np.array(key.qpos, dtype=float)
    qpos[model.jnt_qposadr[model.joint("slider_x").id]] = ic.X0
    key.qpos = qpos.tolist()
    key.ctrl = [start]
    return spec


def export_mjcf(scenario: Scenario, path: str | Path) -> Path:
    """Write the scenario's rig as a stand-alone MJCF file (atomically): the model pendulab
    steps plus a servo and rail limits (:func:`export_spec`), under a header comment that
    says what pendulab adds when it runs the model (forcing law, pulley friction, solenoid)."""
    import xml.etree.ElementTree as ET

    from pendulab.output import write_text_atomic

    spec = export_spec(scenario)
    root = ET.fromstring(full_precision_xml(spec))
    for el in root.iter("key"):
        k = spec.key(el.get("name", ""))
        if k is not None:
            el.set("qpos", _num(k.qpos))
    actuator = root.find("actuator")
    if actuator is not None:
        actuator.insert(0, ET.Comment(
            " control = the servo angle alpha(t) (rad) of the crank drive, which pendulab sets "
            "each step; left alone it stays at the keyframe's value "
            if scenario.excitation.kind == "crank" else
            " control = X0(t) = f0 sin(omega t + theta) (m), which pendulab sets each step; "
            "left alone it stays at the keyframe's value; 0 holds the slider at the rail "
            "centre "))
    ET.indent(root, space="  ")
    lines = []
    for paragraph in _export_header(scenario).split("\n"):
        indent = " " * (len(paragraph) - len(paragraph.lstrip()) + 2)
        lines += textwrap.wrap(paragraph, 96, initial_indent=indent,
                               subsequent_indent=indent + "  ")
    header = "<!--\n" + "\n".join(lines).replace("--", "- -") + "\n-->\n"
    return write_text_atomic(path, header + ET.tostring(root, encoding="unicode") + "\n")
