"""The re-tension jerks of the main cable and of the m1-m2 rope with pulley friction in them
(models/jerk.py, docs/physics.md "Friction in the re-tension jerks"): the impulse ratio across
the pulleys is the pulley law's, and the energy a jerk takes equals what its impulses dissipate
(plus the slider's work) to round-off."""

from __future__ import annotations

import numpy as np
import pytest

import pendulab
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.generated.equations import pulley_tensions
from pendulab.models.jerk import (
    JERK_CABLE,
    JERK_D_CABLE,
    JERK_D_FRICTION,
    JERK_D_LINK,
    JERK_F1,
    JERK_F2,
    JERK_J0,
    JERK_J1,
    JERK_J2,
    JERK_JL,
    JERK_LINK,
    JERK_W_SLIDER,
    N_JERK,
    jerk,
)
from pendulab.models.rig_terms import excitation, taut_yM

ENERGY_CLOSURE = 1e-9  # J: the bound; the balance closes to about 1e-14 J
MU = [0.01, 0.01]


def _rig(cable: str, mu=MU):
    """Table 1 case IV's rig (cable link) with friction mu and the main cable ``cable``."""
    sc = pendulab.load_scenario("table1/case04", overrides={
        "friction.mu": mu, "rig.cable": cable, "rig.link": "unilateral"})
    return P.pack(sc)


def _state(packed, t, *, l2_dot=0.0, closing=0.0):
    """A state at t (s): m1 swinging and descending, m2 at the rope's length (l2 = 0) moving
    apart at l2_dot (m/s); with a unilateral cable M on its taut position, falling faster than
    the cable allows by ``closing`` (m/s)."""
    p = packed.p
    y = np.zeros(packed.n_state)
    y[:8] = [0.6, 0.0, 0.4, -0.3, 0.8, l2_dot, 1.5, -2.0]
    if p[P.IDX_YM] >= 0:
        iy = int(p[P.IDX_YM])
        X0, X0d, _ = excitation(t, p)
        y[iy] = taut_yM(y, X0, p)
        y[iy + 1] = -(X0d + y[4]) + closing
    return y


def _balance(t, y, p, mode_before, mode_after, which):
    """(energy change, the jerk's balance W_slider - D, the record, y after)."""
    after = y.copy()
    out = np.zeros(N_JERK)
    jerk(t, after, p, bool(mode_before & K.SLACK), bool(mode_before & K.LINK_SLACK), which,
         out)
    dE = K.energy(t, after, p, mode_after) - K.energy(t, y, p, mode_before)
    W = out[JERK_W_SLIDER] - out[JERK_D_FRICTION] - out[JERK_D_CABLE] - out[JERK_D_LINK]
    return dE, W, out, after


T_JERK = 0.1  # s: the slider moves (X0' = f0 omega cos(omega t) = 0.014 m/s)


@pytest.mark.parametrize("link_slack", [False, True])
def test_cable_jerk_with_friction_closes_its_energy_balance(link_slack):
    packed = _rig("unilateral")
    p = packed.p
    mode = K.SLACK | (K.LINK_SLACK if link_slack else 0)
    y = _state(packed, T_JERK, l2_dot=-0.2 if link_slack else 0.0, closing=0.7)
    y[1] = -0.05 if link_slack else 0.0
    dE, W, out, after = _balance(T_JERK, y, p, mode, mode & ~K.SLACK, JERK_CABLE)
    iy = int(p[P.IDX_YM])
    assert after[4] + after[iy + 1] + excitation(T_JERK, p)[1] == pytest.approx(0.0, abs=1e-14)
    assert dE < 0.0 and abs(dE - W) < ENERGY_CLOSURE
    # the impulse ratio across both pulleys is the pulley law's, a few % at mu = 0.01
    _, _, ratio, _ = pulley_tensions(y[2], y[4], excitation(T_JERK, p)[1], out[JERK_F1],
                                     out[JERK_F2], 0.0, 0.0, p[P.CS])
    assert out[JERK_J2] / out[JERK_J0] == pytest.approx(ratio, rel=1e-14)
    assert 0.01 < abs(ratio - 1.0) < 0.05
    assert out[JERK_D_FRICTION] > 0.0 and out[JERK_D_CABLE] > 0.0
    assert out[JERK_J0] < out[JERK_J1] < out[JERK_J2]  # m1 descends: the m1 side pulls harder


@pytest.mark.parametrize("cable", ["bilateral", "unilateral"])
def test_link_jerk_through_the_taut_cable_closes_its_energy_balance(cable):
    packed = _rig(cable)
    p = packed.p
    y = _state(packed, T_JERK, l2_dot=0.9)
    dE, W, out, after = _balance(T_JERK, y, p, K.LINK_SLACK, 0, JERK_LINK)
    assert after[5] == pytest.approx(0.0, abs=1e-14)  # the rope stops stretching
    assert dE < 0.0 and abs(dE - W) < ENERGY_CLOSURE
    # the rope jerks m1 down, the cable jerks M up: J0 = M dl1', J2 = P J0 over the pulleys
    assert out[JERK_JL] > 0.0 and out[JERK_J0] == pytest.approx(p[P.M] * (after[4] - y[4]))
    assert 0.01 < out[JERK_J2] / out[JERK_J0] - 1.0 < 0.05
    assert out[JERK_D_FRICTION] > 0.0 and out[JERK_D_LINK] > 0.0


def test_link_jerk_with_the_cable_slack_moves_only_m1_and_m2():
    packed = _rig("unilateral")
    p = packed.p
    y = _state(packed, T_JERK, l2_dot=0.9, closing=-0.3)
    mode = K.SLACK | K.LINK_SLACK
    dE, W, out, after = _balance(T_JERK, y, p, mode, K.SLACK, JERK_LINK)
    iy = int(p[P.IDX_YM])
    assert after[iy + 1] == y[iy + 1] and out[JERK_J0] == 0.0 and out[JERK_D_FRICTION] == 0.0
    assert abs(dE - W) < ENERGY_CLOSURE


def test_frictionless_jerk_applies_one_impulse_on_both_sides():
    packed = _rig("unilateral", mu=[0.0, 0.0])
    y = _state(packed, T_JERK, closing=0.7)
    dE, W, out, _ = _balance(T_JERK, y, packed.p, K.SLACK, 0, JERK_CABLE)
    assert out[JERK_J2] == out[JERK_J0] and out[JERK_D_FRICTION] == 0.0
    assert abs(dE - W) < ENERGY_CLOSURE


def test_rope_jerk_that_would_push_the_unilateral_cable_slackens_it():
    """m2 above m1: the rope jerks m1 up, which a cable cannot follow by pushing M: the cable goes
    slack in the jerk and M keeps its speed; the bilateral cable pushes (J0 < 0)."""
    packed = _rig("unilateral")
    p = packed.p
    y = _state(packed, T_JERK, l2_dot=0.9)
    y[3] = 3.0  # phi2 (rad): m2 nearly straight above m1
    iy = int(p[P.IDX_YM])
    X0, X0d, _ = excitation(T_JERK, p)
    after = y.copy()
    mode = K.jump(T_JERK, after, p, K.LINK_SLACK, K.EV_LINK)
    assert mode & K.SLACK and after[5] == 0.0
    assert after[iy] == taut_yM(y, X0, p) and after[iy + 1] == -(X0d + y[4])  # M unjerked
    assert after[4] < y[4]  # m1 jerked up: the cable's path shortens, it is slack
    # the same state with the cable held taut would need J0 < 0
    _, _, out, _ = _balance(T_JERK, y, _rig("bilateral").p, K.LINK_SLACK, 0, JERK_LINK)
    assert out[JERK_J0] < 0.0
