"""The pymunk backend's compiled cable: struct offsets, the callback Chipmunk calls, the law it
evaluates, and no Python between two samples."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import pendulab

pytest.importorskip("pymunk")

from pymunk._chipmunk_cffi import ffi, lib  # noqa: E402

from pendulab.backend import initial_vector  # noqa: E402
from pendulab.backends.pymunk import cable_kernel as ck  # noqa: E402
from pendulab.backends.pymunk import chipmunk_raw as raw  # noqa: E402
from pendulab.backends.pymunk.backend import run_fixed_step  # noqa: E402
from pendulab.backends.pymunk.scene import build_scene  # noqa: E402

VARIANT = "engine_agreement:friction_solenoid"
OPTS = {"cable_stiffness": 1e8, "cable_damping": 2000.0, "iterations": 10}


def _scene(variant: str = VARIANT):
    sc = pendulab.load_scenario(variant)
    return sc, build_scene(sc, initial_vector(sc), sc.simulation.t_start,
                           cable_stiffness=OPTS["cable_stiffness"],
                           cable_damping=OPTS["cable_damping"])


def _words(body) -> np.ndarray:
    """The body's struct words as a writable float64 view (what the kernel reads)."""
    buf = ffi.buffer(ffi.cast("double *", body._body), 8 * raw.BODY_WORDS)
    return np.frombuffer(buf, dtype=np.float64)


def test_layout_offsets_match_accessors():
    _, scene = _scene()
    raw.verify_layout(scene.space, [scene.M, scene.m1, scene.m2])
    for body in (scene.M, scene.m1):
        w = _words(body)
        assert tuple(w[raw.BODY_POSITION:raw.BODY_POSITION + 2]) == tuple(body.position)
        assert tuple(w[raw.BODY_VELOCITY:raw.BODY_VELOCITY + 2]) == tuple(body.velocity)


def test_wrong_offset_fails_loudly(monkeypatch):
    _, scene = _scene()
    monkeypatch.setattr(raw, "BODY_VELOCITY", raw.BODY_POSITION)
    with pytest.raises(raw.ChipmunkLayoutError, match=r"cpBody\.v"):
        raw.verify_layout(scene.space, [scene.m1])


def test_groove_runs_the_compiled_pre_solve():
    _, scene = _scene()
    fn = lib.cpConstraintGetPreSolveFunc(scene.groove._constraint)
    assert raw.address(fn) == ck.pre_solve_address()
    data = lib.cpSpaceGetUserData(scene.space._space)
    assert raw.address(data) == scene.cable.links.ctypes.data


def test_compiled_cable_forces_match_the_law():
    """The kernel's forces on M and m1 against the law written out here with the shared
    actuator objects, in a taut state with friction and solenoid on."""
    sc, scene = _scene()
    c, act = scene.cable, scene.act
    t, X0, X0d = 0.37, 0.012, -0.05
    c.t, c.X0, c.X0_dot = t, X0, X0d
    # m1 moved off the rest state so that the cable is stretched (by 3 um), slides and swings
    scene.m1.position = (scene.m1.position.x, scene.m1.position.y + 3e-6)
    scene.m1.velocity = (0.3, -0.05)
    scene.M.velocity = (0.0, 0.1)
    Mw, m1w = _words(scene.M), _words(scene.m1)
    ck.cable_forces(c.state, c.p, Mw, m1w)

    r = sc.rig
    yM, vyM = scene.M.position.y, scene.M.velocity.y
    (x1, y1), (vx1, vy1) = scene.m1.position, scene.m1.velocity
    dx = x1 - X0
    l1 = math.hypot(dx, y1)
    ex, ey = dx / l1, y1 / l1
    l1d = ex * (vx1 - X0d) + ey * vy1
    T = OPTS["cable_stiffness"] * (yM + r.s + X0 + l1 - r.Ln) + OPTS["cable_damping"] * (
        vyM + X0d + l1d)
    F_em = act.solenoid_force(t, yM)
    T_R = act.friction_jump(math.atan2(dx, y1), l1d, X0d, r.M * r.g - F_em)
    assert T > 1.0 and T_R != 0.0 and F_em != 0.0
    assert c.tension == pytest.approx(T, rel=1e-9)
    assert c.friction == pytest.approx(T_R, rel=1e-9)
    force_M, force_m1 = tuple(scene.M.force), tuple(scene.m1.force)
    assert force_M == pytest.approx((0.0, -T - F_em), rel=1e-9)
    assert force_m1 == pytest.approx((-(T + T_R) * ex, -(T + T_R) * ey), rel=1e-9)

    row = np.empty(len(ck.LOG))
    m2 = raw.address(scene.m2._body)
    assert ck.sample_row(c.state, c.p, raw.address(scene.M._body), raw.address(scene.m1._body),
                         m2, t, X0, X0d, row, 1e6)
    logged = dict(zip(ck.LOG, row))
    # the sample evaluates the same law with the same (current) velocities
    assert logged["tension"] == pytest.approx(T, rel=1e-9)
    assert logged["friction"] == pytest.approx(T_R, rel=1e-9)
    assert logged["F_em"] == F_em
    assert (logged["x1"], logged["vy1"]) == (x1, vy1)


def test_no_python_between_samples():
    """Ten times the steps per output interval, the same Python calls: the steps run in
    compiled code only (Chipmunk's step and the compiled pre-solve)."""
    sc = pendulab.load_scenario("engine_agreement")
    t_out = np.linspace(0.0, 0.02, 3)
    y0 = initial_vector(sc)

    def python_calls(h: float) -> int:
        calls = 0

        def count(frame, event, arg):
            nonlocal calls
            calls += event == "call"

        sys.setprofile(count)
        try:
            run = run_fixed_step(sc, t_out, y0, h, OPTS)
        finally:
            sys.setprofile(None)
        assert run.status == "completed" and run.n_steps == round(0.02 / h)
        return calls

    python_calls(1e-4)  # imports and first calls out of the way
    assert python_calls(1e-5) == python_calls(1e-4)
