"""The rig as an Exudyn multibody system (2-D items, Exudyn frame: x right, y UP).

Model frame (X right, Y down) to Exudyn: x = X, y = -Y; gravity is (0, -g). Items:

- ground (``ObjectGround``) holding the fixed sheave O1 at (-s, 0);
- M and the slider as ``Node1D`` + ``ObjectMass1D`` on their lines (M vertical through
  x = -s below O1, the slider on y = 0): one coordinate each, the displacement from the
  start, and no constraint holding them there; m1 as ``NodeRigidBody2D`` +
  ``ObjectRigidBody2D`` (the reeving system needs rigid-body markers at every sheave and rope
  end; with zero radii the rotation carries no load and stays at rest, unconstrained); m2 as
  ``NodePoint2D`` + ``MassPoint2D``. The slider's x follows X0(t) through the one
  ``CoordinateConstraint`` with ``offsetUserFunction`` (X0) and ``offsetUserFunction_t``
  (X0'). Rigid bodies for all three held by five coordinate constraints gave the same motion
  (to 2e-9 m) at 1.6x the cost;
- the cable M -> O1 -> O2 -> m1 as one ``ReevingSystemSprings`` (zero sheave radii, reference
  length Ln, axial stiffness EA and damping DA per length, a regularization force);
- the m1-m2 link as a ``SpringDamper`` (k, c, free length l20), or for connection "cable" a
  ``SpringDamper`` whose symbolic user function (C++) is tension-only (option
  ``link_stiffness``, else ``rig.link_cable_stiffness``);
- the solenoid force on M as a ``CoordinateSpringDamper`` user force on M's coordinate, and
  the pulley friction jump T_R as a ``SpringDamper`` user force between the slider and m1 (along
  O2 -> m1, positive = tension): both evaluate the shared compiled actuator kernels at every
  Newton iteration of every step, so they see the same state as the rest of the residual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pendulab.models import geometry
from pendulab.models import kernel as K
from pendulab.models.actuators.shared import ActuatorSet
from pendulab.scenario import Scenario

from .friction_force import pulley_friction

# Mass (kg) of the slider: it is prescribed, so its value does not enter the rig's motion.
SLIDER_MASS = 1.0
#: inertia (kg m^2) of m1's body: its rotation carries no load and does not enter the motion
BODY_INERTIA = 1.0e-3
#: rotation matrices taking a 1-D mass's local x onto Exudyn x (0) or y (1)
LINE_ROTATIONS = ([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, -1, 0], [1, 0, 0], [0, 0, 1]])


@dataclass
class ExudynRig:
    """The built system and the indices the backend reads back."""

    SC: Any
    mbs: Any
    nodes: dict[str, int]
    objects: dict[str, int]
    sensors: dict[str, int] = field(default_factory=dict)
    user_functions: list[Any] = field(default_factory=list)  # kept alive for the C++ side


def _to_engine(x: float, y: float) -> list[float]:
    """Model frame (Y down) -> Exudyn frame (y up)."""
    return [x, -y]


def initial_tension(scenario: Scenario, y0: np.ndarray, t0: float, act: ActuatorSet) -> float:
    """Cable tension at M (N) of the taut reference at (t0, y0): M (g + X0'' + l1'') - F_em."""
    from pendulab import models

    l1_ddot = float(models.rhs(scenario, t0, y0)[4])
    X0_ddot = act.excitation(t0)[2]
    yM = scenario.rig.Ln - scenario.rig.s - act.excitation(t0)[0] - y0[0]
    r = scenario.rig
    return r.M * (r.g + X0_ddot + l1_ddot) - act.solenoid_force(t0, yM)


def slider_drive(scenario: Scenario, mbs: Any, act: ActuatorSet, x_ref: float,
                 keep: list[Any]) -> dict[str, Any]:
    """Offset functions X0(t) - x_ref (m) and X0'(t) (m/s) for the slider's constraint.

    The sine is a symbolic user function (evaluated in C++, no Python call per Newton
    iteration); the crank drive calls the shared compiled kernel from Python.
    """
    exc = scenario.excitation
    if exc.kind == "none":
        return {}
    if exc.kind == "sine":
        import exudyn as exu
        from exudyn.advancedUtilities import CreateSymbolicUserFunction

        sym = exu.symbolic
        f0, w, th = exc.f0, exc.omega, exc.theta

        def sine(mbs_, t, item, lOffset):
            return f0 * sym.sin(w * t + th) - x_ref

        def sine_t(mbs_, t, item, lOffset):
            return f0 * w * sym.cos(w * t + th)

        funcs = [CreateSymbolicUserFunction(mbs, f, name,
                                            itemTypeName="ObjectConnectorCoordinate")
                 for f, name in ((sine, "offsetUserFunction"),
                                 (sine_t, "offsetUserFunction_t"))]
    else:
        def crank(mbs_, t, item, lOffset):
            return act.excitation(t)[0] - x_ref

        def crank_t(mbs_, t, item, lOffset):
            return act.excitation(t)[1]

        funcs = [crank, crank_t]
    keep += funcs  # the symbolic expression trees must outlive the solve
    return {"offsetUserFunction": funcs[0], "offsetUserFunction_t": funcs[1]}


def build_rig(scenario: Scenario, y0: np.ndarray, t0: float, opts: dict[str, Any],
              act: ActuatorSet) -> ExudynRig:
    """Build the mbs for the 8-state ``y0`` (SI) at time ``t0`` (s); ``opts`` from OPTIONS."""
    import exudyn as exu
    from exudyn import itemInterface as ii
    from exudyn.advancedUtilities import CreateSymbolicUserFunction

    r = scenario.rig
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    nodes: dict[str, int] = {}
    objects: dict[str, int] = {}
    keep: list[Any] = []

    X0, X0d, _ = act.excitation(t0)
    q, qd = y0[:4], y0[4:]
    pos = geometry.positions(q, X0, r.s, r.Ln, r.l20)
    vel = geometry.velocities(q, qd, X0d, r.l20)
    g = r.g

    ground = mbs.AddObject(ii.ObjectGround(referencePosition=[0, 0, 0]))
    n_gc = mbs.AddNode(ii.NodePointGround(referenceCoordinates=[0, 0, 0]))
    m_gc = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=n_gc, coordinate=0))

    def line_mass(name: str, mass: float, x: float, y: float, v: float, axis: int) -> int:
        # a mass on a line through (x, y) along Exudyn x (axis 0) or y (axis 1): one
        # coordinate, the displacement from the start, and no constraint holding it there
        n = mbs.AddNode(ii.Node1D(referenceCoordinates=[0.0], initialVelocities=[v]))
        b = mbs.AddObject(ii.ObjectMass1D(mass=mass, nodeNumber=n,
                                          referencePosition=[*_to_engine(x, y), 0.0],
                                          referenceRotation=LINE_ROTATIONS[axis],
                                          visualization=ii.VObjectMass1D(show=False)))
        nodes[name], objects[name] = n, b
        return b

    def free_body(name: str, mass: float, x: float, y: float, vx: float, vy: float) -> int:
        # a 2-D rigid body, for the rope end the reeving system needs a rigid marker at; its
        # rotation is free but carries no load (zero sheave radius), so it stays at rest
        n = mbs.AddNode(ii.NodeRigidBody2D(referenceCoordinates=[*_to_engine(x, y), 0.0],
                                           initialVelocities=[vx, -vy, 0.0]))
        b = mbs.AddObject(ii.ObjectRigidBody2D(mass=mass, inertia=BODY_INERTIA, nodeNumber=n,
                                               visualization=ii.VObjectRigidBody2D(show=False)))
        nodes[name], objects[name] = n, b
        return b

    def point_mass(name: str, mass: float, x: float, y: float, vx: float, vy: float) -> int:
        n = mbs.AddNode(ii.NodePoint2D(referenceCoordinates=_to_engine(x, y),
                                       initialVelocities=[vx, -vy]))
        b = mbs.AddObject(ii.MassPoint2D(mass=mass, nodeNumber=n,
                                         visualization=ii.VMassPoint2D(show=False)))
        nodes[name], objects[name] = n, b
        return b

    def weight(b: int) -> None:
        mm = mbs.AddMarker(ii.MarkerBodyMass(bodyNumber=b))
        mbs.AddLoad(ii.LoadMassProportional(markerNumber=mm, loadVector=[0, -g, 0]))

    # start the cable at the stretch that carries the reference's initial tension: a cable
    # started unstretched rings in its axial mode (about 1.5 ms period) for the whole run
    k_axial = opts["cable_stiffness"] / r.Ln
    stretch = max(initial_tension(scenario, y0, t0, act), 0.0) / k_axial
    yM_start = float(pos.yM) + stretch  # model frame, Y down
    yM_ref = -yM_start  # Exudyn y of M's reference position (M's coordinate is from there)
    bM = line_mass("M", r.M, float(pos.xM), yM_start, -float(vel["vyM"]), axis=1)
    weight(bM)
    nM = nodes["M"]
    bS = line_mass("slider", SLIDER_MASS, float(X0), 0.0, float(X0d), axis=0)
    nS = nodes["slider"]

    # the constraint reads the node coordinate, i.e. the displacement from X0(t0)
    x_ref = float(X0)
    m_S = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=nS, coordinate=0))
    objects["slider_drive"] = mbs.AddObject(ii.CoordinateConstraint(
        markerNumbers=[m_gc, m_S], **slider_drive(scenario, mbs, act, x_ref, keep)))

    b1 = free_body("m1", r.m1, float(pos.x1), float(pos.y1), float(vel["vx1"]),
                    float(vel["vy1"]))
    weight(b1)
    n1 = nodes["m1"]

    def at(b: int, local: tuple[float, float] = (0.0, 0.0)) -> int:
        return mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=b, localPosition=[*local, 0.0]))

    mk_M, mk_O1, mk_O2, mk_1 = at(bM), at(ground, (-r.s, 0.0)), at(bS), at(b1)
    objects["cable"] = mbs.AddObject(ii.ReevingSystemSprings(
        markerNumbers=[mk_M, mk_O1, mk_O2, mk_1],
        stiffnessPerLength=opts["cable_stiffness"],
        dampingPerLength=opts["cable_damping"],
        regularizationForce=opts["regularization_force"],
        referenceLength=r.Ln,
        sheavesAxes=exu.Vector3DList([[0, 0, 1]] * 4),
        sheavesRadii=[0.0] * 4,
        visualization=ii.VReevingSystemSprings(show=False)))

    if r.connection != "none":
        b2 = point_mass("m2", r.m2, float(pos.x2), float(pos.y2), float(vel["vx2"]),
                        float(vel["vy2"]))
        weight(b2)
        mk_2 = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=b2, localPosition=[0, 0, 0]))
        mk_1p = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=b1, localPosition=[0, 0, 0]))
        if r.connection == "spring":
            objects["link"] = mbs.AddObject(ii.SpringDamper(
                markerNumbers=[mk_1p, mk_2], stiffness=r.k, damping=r.c, referenceLength=r.l20,
                visualization=ii.VSpringDamper(show=False)))
        else:
            # the backend's option link_stiffness, else the rig's (backend.link_stiffness)
            kc = float(opts.get("link_stiffness") or r.link_cable_stiffness)
            # critical-ish damping of the stiff rope against the lighter body, only while taut
            cc = opts["link_cable_damping_ratio"] * 2.0 * math.sqrt(kc * r.m2)

            # a symbolic user function: evaluated in C++, also in the Jacobian's differences
            sym = exu.symbolic

            def rope_force(mbs_, t, item, deltaL, deltaL_t, stiffness, damping, force):
                return sym.IfThenElse(deltaL > 0.0, kc * deltaL + cc * deltaL_t, sym.Real(0.0))

            rope = CreateSymbolicUserFunction(mbs, rope_force, "springForceUserFunction",
                                              itemTypeName="ObjectConnectorSpringDamper")
            keep.append(rope)
            objects["link"] = mbs.AddObject(ii.SpringDamper(
                markerNumbers=[mk_1p, mk_2], stiffness=kc, damping=cc, referenceLength=r.l20,
                springForceUserFunction=rope, visualization=ii.VSpringDamper(show=False)))

    p_act = act.p
    if scenario.coils.enabled:
        def solenoid(mbs_, t, item, displacement, velocity, stiffness, damping, offset):
            # the connector force acts against +displacement of the second marker: return
            # -F so that F (upward, +y) pushes M up
            return -K.solenoid(t, -(yM_ref + displacement), p_act)[0]

        keep.append(solenoid)
        mc = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=nM, coordinate=0))
        objects["solenoid"] = mbs.AddObject(ii.CoordinateSpringDamper(
            markerNumbers=[m_gc, mc], springForceUserFunction=solenoid,
            visualization=ii.VCoordinateSpringDamper(show=False)))

    # the ODE2 indices of the coordinates the friction force reads, set once assembled
    ode2 = np.zeros(4, np.int64)
    if scenario.friction.model != "none":
        cable = objects["cable"]
        quasi = scenario.friction.normal_tension == "quasi_static"
        Force = exu.OutputVariableType.ForceLocal
        coordinates = mbs.systemData.GetODE2Coordinates
        start = np.array([float(pos.x1), -float(pos.y1), x_ref, yM_ref])
        M = act.M

        def friction(mbs_, t, item, deltaL, deltaL_t, stiffness, damping, force):
            # the current Newton iterate's coordinates in one read; the cable's tension only
            # where the law uses it
            T_cable = 0.0 if quasi else mbs_.GetObjectOutput(cable, Force)
            return pulley_friction(t, coordinates(), ode2, start, deltaL_t, T_cable, quasi, M,
                                   g, p_act)

        keep.append(friction)
        objects["friction"] = mbs.AddObject(ii.SpringDamper(
            markerNumbers=[mk_O2, mk_1],
            referenceLength=0.0, springForceUserFunction=friction,
            visualization=ii.VSpringDamper(show=False)))

    rig = ExudynRig(SC=SC, mbs=mbs, nodes=nodes, objects=objects, user_functions=keep)
    OV = exu.OutputVariableType
    for name, b in objects.items():
        if name not in nodes:
            continue
        for kind, ov in (("pos", OV.Position), ("vel", OV.Velocity)):
            rig.sensors[f"{name}_{kind}"] = mbs.AddSensor(ii.SensorBody(
                bodyNumber=b, outputVariableType=ov, storeInternal=True, writeToFile=False))
    rig.sensors["tension"] = mbs.AddSensor(ii.SensorObject(
        objectNumber=objects["cable"], outputVariableType=OV.ForceLocal, storeInternal=True,
        writeToFile=False))
    mbs.Assemble()
    ltg = mbs.systemData.GetNodeLTGODE2
    ode2[:] = [ltg(n1)[0], ltg(n1)[1], ltg(nS)[0], ltg(nM)[0]]
    return rig
