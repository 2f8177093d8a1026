"""The kernel variants compute what the general functions compute, bit for bit.

``kernel.reference_functions`` hands a spring-linked run without the exact stick-slip law the
smooth-law variants (``rhs_spring``, ``events_spring``, ``diagnostics_spring``,
``jump_bilateral`` / ``jump_smooth``; ``events_analysis`` on the analysis path, any connection),
whose stick-slip, analysis-path and re-tension branches numba prunes at compile time and which
are handed only the spring link's equations, and a run of the plain class
(``kernel.plain_class``: a taut bilateral cable, no coils, no friction or the tanh law) the
plain variants (``rhs_plain``, ``events_plain``, ``diagnostics_plain``), which prune the slack
cable, the solenoid and the LuGre law as well (``benchmarks/compile_profile.py`` shows what is
then not compiled); the branches they keep are the general functions' own code, so the
numbers must not move.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from pendulab import load_scenario
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.parameters import pack

GENERAL = (K.rhs, K.events, K.diagnostics)
VARIANTS = {"spring": (K.rhs_spring, K.events_spring, K.diagnostics_spring),
            "cable": GENERAL, "none": GENERAL}
PLAIN = (K.rhs_plain, K.events_plain, K.jump_bilateral, K.diagnostics_plain)


def _random_states(sc, rng, n, scale):
    y0 = np.zeros(pack(sc).n_state)
    y0[:8] = sc.initial_state()
    ys = np.tile(y0, (n, 1))
    ys[:, :8] += scale * rng.standard_normal((n, 8))
    return ys


def _assert_same_bits(sc, p, functions, modes, seed):
    """The functions (rhs, events, jump, diagnostics) against the general ones at random
    states near the scenario's start, in each of ``modes``, bit for bit."""
    rhs, events, jump, diagnostics = functions
    rng = np.random.default_rng(seed)
    for y0 in _random_states(sc, rng, 200, 0.3):
        t = float(rng.uniform(0.0, 100.0))
        for mode in modes:
            y = y0.copy()
            ref, got = np.empty(y.size), np.empty(y.size)
            K.rhs(t, y, p, mode, ref)
            rhs(t, y, p, mode, got)
            np.testing.assert_array_equal(got, ref)
            K.events(t, y, p, mode, ref[:K.N_EVENTS])
            events(t, y, p, mode, got[:K.N_EVENTS])
            np.testing.assert_array_equal(got[:K.N_EVENTS], ref[:K.N_EVENTS])
            for k in range(K.N_EVENTS):
                y_ref, y_got = y.copy(), y.copy()
                assert jump(t, y_got, p, mode, k) == K.jump(t, y_ref, p, mode, k)
                np.testing.assert_array_equal(y_got, y_ref)
    ts = rng.uniform(0.0, 100.0, 20)
    ys = _random_states(sc, rng, 20, 0.1)
    for mode in modes:
        ms = np.full(20, mode, dtype=np.int64)
        ref, got = np.zeros((20, 16)), np.zeros((20, 16))
        K.diagnostics(ts, ys, ms, p, ref)
        diagnostics(ts, ys, ms, p, got)
        np.testing.assert_array_equal(got, ref)


@pytest.mark.parametrize("connection", ["spring", "cable", "none"])
@pytest.mark.parametrize("cable", ["bilateral", "unilateral"])
def test_smooth_variants_are_bit_identical_to_the_general_functions(connection, cable):
    over = {"rig.cable": cable, "rig.connection": connection}
    if connection == "cable":
        over["rig.link"] = "bilateral"  # the rope runs on the general functions
    sc = load_scenario("fig09_bifurcation", over)
    p = pack(sc).p
    functions = K.reference_functions(p)
    if connection == "spring" and cable == "bilateral":
        assert functions == PLAIN
    elif connection == "spring":
        assert functions == (*VARIANTS["spring"][:2], K.jump_smooth, VARIANTS["spring"][2])
    else:
        assert functions == (K.rhs, K.events, K.jump, K.diagnostics)
    _assert_same_bits(sc, p, functions, (0, K.SLACK) if cable == "unilateral" else (0,), 5)


# bundled scenarios of the plain class: tanh (viscous pulleys) and no friction, sine, crank and
# no slider
PLAIN_SCENARIOS = ["fig09_bifurcation", "fig08_friction:viscous", "fig07_crank_kinematics",
                   "engine_agreement:crank", "conservative"]


@pytest.mark.parametrize("name", PLAIN_SCENARIOS)
def test_plain_variants_are_bit_identical_on_the_scenarios_that_select_them(name):
    sc = load_scenario(name)
    p = pack(sc).p
    assert K.plain_class(p) and K.reference_functions(p) == PLAIN
    _assert_same_bits(sc, p, PLAIN, (0,), 17)


@pytest.mark.parametrize("over", [{"coils.enabled": True}, {"friction.model": "lugre"},
                                  {"rig.cable": "unilateral"}])
def test_coils_lugre_and_the_slack_cable_get_the_spring_variants(over):
    """What the plain variants prune (the solenoid, the LuGre law, the slack cable) sends a
    spring-linked run to the spring variants, which keep it: the general functions' bits."""
    sc = load_scenario("fig09_bifurcation", over)
    p = pack(sc).p
    assert not K.plain_class(p)
    jump = K.jump_smooth if over == {"rig.cable": "unilateral"} else K.jump_bilateral
    rhs, events, diagnostics = VARIANTS["spring"]
    assert K.reference_functions(p) == (rhs, events, jump, diagnostics)
    _assert_same_bits(sc, p, (rhs, events, jump, diagnostics),
                      (0, K.SLACK) if p[P.CABLE_UNILATERAL] == 1.0 else (0,), 23)
    if p[P.CABLE_UNILATERAL] == 0.0:  # on the analysis path: the spring diagnostics too
        p[P.ANALYSIS_PATH] = 1.0
        assert K.reference_functions(p)[3] is diagnostics


@pytest.mark.parametrize("connection", ["spring", "cable", "none"])
def test_analysis_path_events_are_bit_identical_to_the_general_events(connection):
    sc = load_scenario("fig09_bifurcation", {"rig.connection": connection,
                                             "rig.link": "bilateral"})
    p = pack(sc).p
    p[P.ANALYSIS_PATH] = 1.0
    rhs, events, jump, diagnostics = K.reference_functions(p)
    assert (rhs, events, jump) == (K.analysis_rhs(p), K.events_analysis, K.jump_bilateral)
    assert diagnostics is (K.diagnostics_plain if connection == "spring" else K.diagnostics)
    rng = np.random.default_rng(11)
    ref, got = np.empty(K.N_EVENTS), np.empty(K.N_EVENTS)
    for y in _random_states(sc, rng, 100, 0.3):
        t = float(rng.uniform(0.0, 100.0))
        K.events(t, y, p, 0, ref)
        events(t, y, p, 0, got)
        np.testing.assert_array_equal(got, ref)


def test_the_stick_slip_law_and_the_rope_get_the_general_functions():
    general = (K.rhs, K.events, K.jump, K.diagnostics)
    p = pack(load_scenario("fig09_bifurcation", {"friction.model": "stick_slip"})).p
    assert K.reference_functions(p) == general
    p = pack(load_scenario("fig09_bifurcation", {"rig.connection": "cable",
                                                  "rig.link": "unilateral"})).p
    assert K.reference_functions(p) == general


@njit(cache=True, error_model="numpy")
def _tangent_with_jacobian_array(t, Y, p, dYdt):
    """The tangent equations as they were before kernel._tangent_spring: the Jacobian as an
    array (the array LU), then J Phi and tr J in rhs_tangent's loop order."""
    k = (Y.size - 9) // 8
    J = np.empty((8, 8))
    qdd = np.empty(4)
    K._jacobian_arrays(t, Y[:8], p, J, qdd)
    for i in range(4):
        dYdt[i] = Y[4 + i]
        dYdt[4 + i] = qdd[i]
    tr = 0.0
    for i in range(8):
        tr += J[i, i]
        for c in range(k):
            acc = 0.0
            for j in range(8):
                acc += J[i, j] * Y[8 + j * k + c]
            dYdt[8 + i * k + c] = acc
    dYdt[Y.size - 1] = tr


@pytest.mark.parametrize("k", [1, 8])
def test_tangent_equations_without_the_jacobian_array_are_bit_identical(k):
    sc = load_scenario("fig09_bifurcation")
    p = pack(sc).p
    p[P.ANALYSIS_PATH] = 1.0
    rng = np.random.default_rng(7)
    for _ in range(300):
        Y = np.zeros(K.tangent_size(k))
        Y[:8] = np.array(sc.initial_state(), dtype=float) + 0.3 * rng.standard_normal(8)
        Y[8:8 + 8 * k] = rng.standard_normal(8 * k)
        t = float(rng.uniform(0.0, 100.0))
        got, ref = np.empty(Y.size), np.empty(Y.size)
        K.rhs_tangent(t, Y, p, 0, got)
        _tangent_with_jacobian_array(t, Y, p, ref)
        np.testing.assert_array_equal(got, ref)


def test_spring_tangent_variant_is_bit_identical_to_the_general_tangent_equations():
    sc = load_scenario("fig09_bifurcation")
    p = pack(sc).p
    assert K.tangent_rhs(p) is K.rhs_tangent  # off the analysis path: the general function
    p[P.ANALYSIS_PATH] = 1.0
    assert K.tangent_rhs(p) is K.rhs_tangent_spring
    rng = np.random.default_rng(13)
    k = 8
    for _ in range(100):
        Y = np.zeros(K.tangent_size(k))
        Y[:8] = np.array(sc.initial_state(), dtype=float) + 0.3 * rng.standard_normal(8)
        Y[8:8 + 8 * k] = rng.standard_normal(8 * k)
        t = float(rng.uniform(0.0, 100.0))
        got, ref = np.empty(Y.size), np.empty(Y.size)
        K.rhs_tangent_spring(t, Y, p, 0, got)
        K.rhs_tangent(t, Y, p, 0, ref)
        np.testing.assert_array_equal(got, ref)
