"""The rig as a pymunk ``Space``, in model coordinates (m, s; X right, Y DOWN, gravity (0, +g)).

pymunk has no y-up convention of its own (only its drawing utilities assume one), so the space
uses the model frame directly and no coordinate conversion exists anywhere in this backend.

Bodies and elements:

- M, m1, m2: dynamic point masses (pymunk needs a moment > 0: a 1 cm disc's, never excited
  because every force and anchor acts at the centres);
- M runs in a ``GrooveJoint`` on the vertical line x = -s below the fixed pulley O1;
- the slider (moving pulley O2) is a KINEMATIC body whose velocity is set before every step so
  that pymunk's own position update lands it on X0(t + h) of the shared excitation object;
- the m1-m2 link: ``DampedSpring`` (connection "spring": rest length l20, stiffness k, damping
  c) or a ``SlideJoint`` rope 0 <= |r2 - r1| <= l20 (connection "cable"); none for "none";
- the cable M -> O1 -> O2 -> m1 (:class:`CableOverPulleys`): pymunk has no pulley joint and no
  user constraints, so it is a tension-only penalty force element T = max(0, kc (L - Ln) + cc L')
  evaluated in the groove joint's ``pre_solve``. Chipmunk's step moves positions first, then
  runs the pre-solve callbacks, then integrates velocities with the body forces: a force set
  there uses the new positions and acts in the same step (a force set before ``Space.step``
  would use the old positions, a step behind). The pulley friction jump T_R and the solenoid
  force F_em of the shared actuator objects are added in the same callback.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
from pymunk._chipmunk_cffi import ffi, lib

from pendulab.models import geometry
from pendulab.models import parameters as P
from pendulab.models.actuators.shared import ActuatorSet
from pendulab.scenario import Scenario

from . import cable_kernel as ck
from .chipmunk_raw import address, verify_layout

#: radius (m) of the discs whose moments pymunk needs and that the drawing utilities show
BODY_RADIUS = 0.01

STOP_NONE = ck.STOP_NONE
STOP_L1_LOWER = ck.STOP_L1_LOWER
STOP_L1_UPPER = ck.STOP_L1_UPPER


def _disc_moment(mass: float) -> float:
    return pymunk.moment_for_circle(mass, 0.0, BODY_RADIUS)


class CableOverPulleys:
    """Tension-only penalty cable M -> O1 -> O2 -> m1 with pulley friction and solenoid (SI).

    The forces are set by the compiled pre-solve :func:`.cable_kernel._pre_solve`; this object
    owns the arrays it works on (``state``: inputs, constants and outputs at the indices of
    :mod:`.cable_kernel`; ``links``: the addresses the callback finds through the space's user
    data) and keeps them alive as long as the space can step.

    Before every step the driver sets ``t`` (s), ``X0`` (m) and ``X0_dot`` (m/s) to their
    values at the end of the coming step; the callback then sees the step's new positions (and
    the velocities before the step, which only the cable damping uses).

    Normal tension of the friction law: ``"quasi_static"`` uses M g - F_em (state only, exact);
    ``"dynamic"`` uses this element's own penalty tension at M computed in the same callback
    from the same positions (not a step behind; it carries the penalty cable's O(dt) stretch
    rate through the damping term).
    """

    def __init__(self, M_body: pymunk.Body, m1_body: pymunk.Body, scenario: Scenario,
                 act: ActuatorSet, kc: float, cc: float) -> None:
        r = scenario.rig
        self.M_body = M_body
        self.m1_body = m1_body
        self.act = act
        # the compiled kernels index the parameters as a C-contiguous float64 vector
        self.p = np.ascontiguousarray(act.p, dtype=np.float64)
        state = np.zeros(ck.N_STATE)
        state[ck.S] = r.s
        state[ck.LN] = r.Ln
        state[ck.KC] = kc
        state[ck.CC] = cc
        state[ck.FRICTION_ON] = float(scenario.friction.model != "none")
        state[ck.COILS_ON] = float(bool(scenario.coils.enabled))
        state[ck.QUASI_STATIC] = float(scenario.friction.normal_tension == "quasi_static")
        state[ck.MG] = r.M * r.g
        self.state = state
        links = np.zeros(ck.N_LINKS, dtype=np.int64)
        links[ck.LINK_STATE] = state.ctypes.data
        links[ck.LINK_P] = self.p.ctypes.data
        links[ck.LINK_P_SIZE] = self.p.size
        links[ck.LINK_M] = address(M_body._body)
        links[ck.LINK_M1] = address(m1_body._body)
        self.links = links

    def _get(index: int, doc: str) -> property:  # noqa: N805 (a property factory)
        return property(lambda self: float(self.state[index]),
                        lambda self, v: self.state.__setitem__(index, v), doc=doc)

    t = _get(ck.T_END, "time (s) at the end of the coming step")
    X0 = _get(ck.X0, "slider position X0 (m) at the end of the coming step")
    X0_dot = _get(ck.X0_DOT, "slider velocity X0' (m/s) at the end of the coming step")
    tension = _get(ck.TENSION, "penalty tension T (N) of the latest step")
    friction = _get(ck.FRICTION, "friction jump T_R (N) of the latest step")
    peak_tension = _get(ck.PEAK_TENSION, "largest T (N) since the driver reset it")
    del _get

    @property
    def kc(self) -> float:
        """Penalty stiffness (N/m)."""
        return float(self.state[ck.KC])

    @property
    def stop(self) -> int:
        """STOP_* code of the latest step (0: none)."""
        return int(self.state[ck.STOP])

    @property
    def slack_seen(self) -> bool:
        """True once the cable went slack since the driver reset it."""
        return bool(self.state[ck.SLACK_SEEN])

    @slack_seen.setter
    def slack_seen(self, value: bool) -> None:
        self.state[ck.SLACK_SEEN] = float(value)

    def install(self, space: pymunk.Space, constraint: pymunk.Constraint) -> None:
        """Make :func:`.cable_kernel._pre_solve` ``constraint``'s C pre-solve function, with
        this cable's data as the space's user data (offsets checked on this space first)."""
        verify_layout(space, [self.M_body, self.m1_body])
        lib.cpSpaceSetUserData(space._space, ffi.cast("void *", self.links.ctypes.data))
        lib.cpConstraintSetPreSolveFunc(
            constraint._constraint,
            ffi.cast("cpConstraintPreSolveFunc", ck.pre_solve_address()))


@dataclass
class RigScene:
    """A built space and the handles the driver needs."""

    space: pymunk.Space
    M: pymunk.Body
    m1: pymunk.Body
    m2: pymunk.Body | None
    slider: pymunk.Body
    groove: pymunk.GrooveJoint
    link: pymunk.Constraint | None
    cable: CableOverPulleys
    act: ActuatorSet
    sine: tuple[float, float, float] | None  # (f0 m, omega rad/s, theta rad) for inline X0

    def excitation(self, t: float) -> tuple[float, float]:
        """(X0, X0') (m, m/s) at t (s): inline scalar math for the sine, else the kernel."""
        if self.sine is not None:
            f0, w, th = self.sine
            ph = w * t + th
            return f0 * math.sin(ph), f0 * w * math.cos(ph)
        X0, X0d, _ = self.act.excitation(t)
        return X0, X0d


def initial_cable_stretch(scenario: Scenario, t0: float, y0: np.ndarray, kc: float) -> float:
    """Stretch (m) of the penalty cable that carries the model's tension at t0.

    Starting at the rest length would drop the whole tension (about M g) for the first steps
    and ring the cable mode (several kHz); starting pre-stretched leaves only the floor
    T/kc that a penalty cable always has.
    """
    from pendulab.models import tensions

    T0 = tensions(scenario, t0, y0)["T0"]
    return max(T0, 0.0) / kc if math.isfinite(T0) else 0.0


def build_scene(scenario: Scenario, y0: np.ndarray, t0: float, *, cable_stiffness: float,
                cable_damping: float, iterations: int = 10,
                with_shapes: bool = False, shape_radius: float = BODY_RADIUS) -> RigScene:
    """Build the space at time t0 (s) from the generalized state y0 (SI, taut cable).

    ``with_shapes`` adds non-colliding circles (radius about ``shape_radius``, m) and the
    slider rail for pymunk's drawing utilities; they take no part in the dynamics.
    """
    r = scenario.rig
    act = ActuatorSet.from_scenario(scenario)
    sine = None
    if int(act.p[P.EXC_KIND]) == 1:
        sine = (float(act.p[P.EXC_PRM]), float(act.p[P.EXC_PRM + 1]),
                float(act.p[P.EXC_PRM + 2]))
    X0, X0d, _ = act.excitation(t0)

    pos = geometry.positions(y0[:4], X0, r.s, r.Ln, r.l20)
    vel = geometry.velocities(y0[:4], y0[4:], X0d, r.l20)
    stretch = initial_cable_stretch(scenario, t0, y0, cable_stiffness)

    space = pymunk.Space()
    space.gravity = (0.0, r.g)
    space.iterations = iterations

    M = pymunk.Body(r.M, _disc_moment(r.M))
    M.position = (-r.s, float(pos.yM) + stretch)
    M.velocity = (0.0, float(vel["vyM"]))
    m1 = pymunk.Body(r.m1, _disc_moment(r.m1))
    m1.position = (float(pos.x1), float(pos.y1))
    m1.velocity = (float(vel["vx1"]), float(vel["vy1"]))
    slider = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    slider.position = (float(X0), 0.0)
    slider.velocity = (float(X0d), 0.0)
    bodies: list[pymunk.Body] = [M, m1, slider]
    m2 = None
    if r.connection != "none":
        m2 = pymunk.Body(r.m2, _disc_moment(r.m2))
        m2.position = (float(pos.x2), float(pos.y2))
        m2.velocity = (float(vel["vx2"]), float(vel["vy2"]))
        bodies.append(m2)
    space.add(*bodies)

    # the groove comes first among the constraints: its pre-solve (the cable) must read the
    # velocities before the link spring's pre-step adds its impulse to m1
    reach = 2.0 * (r.Ln + r.s) + 1.0
    groove = pymunk.GrooveJoint(space.static_body, M, (-r.s, -reach), (-r.s, reach), (0, 0))
    cable = CableOverPulleys(M, m1, scenario, act, cable_stiffness, cable_damping)
    cable.t, cable.X0, cable.X0_dot = t0, float(X0), float(X0d)
    cable.install(space, groove)
    constraints: list[pymunk.Constraint] = [groove]
    link: pymunk.Constraint | None = None
    if r.connection == "spring":
        link = pymunk.DampedSpring(m1, m2, (0, 0), (0, 0), r.l20, r.k, r.c)
    elif r.connection == "cable":
        link = pymunk.SlideJoint(m1, m2, (0, 0), (0, 0), 0.0, r.l20)
    if link is not None:
        constraints.append(link)
    space.add(*constraints)

    if with_shapes:
        no_collisions = pymunk.ShapeFilter(categories=0, mask=0)
        for b in bodies:
            if b is slider:
                continue
            c = pymunk.Circle(b, shape_radius * (1.5 if b is M else 1.0))
            c.filter = no_collisions
            c.color = (200, 60, 40, 255) if b is M else (40, 90, 200, 255)
            space.add(c)
        pulley = pymunk.Circle(slider, 0.6 * shape_radius)
        fixed = pymunk.Circle(space.static_body, 0.6 * shape_radius, (-r.s, 0.0))
        rail = pymunk.Segment(space.static_body, (-r.s - 0.2, 0.0), (0.6, 0.0),
                              0.1 * shape_radius)
        for shape in (pulley, fixed, rail):
            shape.filter = no_collisions
            shape.color = (90, 90, 90, 255)
        space.add(pulley, fixed, rail)

    return RigScene(space, M, m1, m2, slider, groove, link, cable, act, sine)
