"""The solenoid-pair actuator: fields, forces against docs/physics.md and magpylib, switching,
shape classification, scenario validation and the Fig. 5 study."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.constants import mu_0
from scipy.integrate import dblquad, solve_ivp

from pendulab.models.actuators.solenoid import (
    CoilGeometry,
    MagnetGeometry,
    SingleCoil,
    SolenoidPair,
    axial_field,
    axial_field_d2,
    classify_force_shape,
    current_fraction,
    current_fraction_array,
    face_field,
    loop_field_z,
    loop_mutual_inductance,
    quadrature_orders,
    single_coil_force,
    solenoid_force_kernel,
    validate_coils,
)
from pendulab.scenario import Scenario, ScenarioError, load_scenario

COIL = CoilGeometry()  # docs/physics.md's set: Lc 40 mm, R1 15 mm, R2 30 mm, N 700
MAGNET = MagnetGeometry()  # Br 1.2 T, d1 8 mm, d2 22 mm, l 40 mm
SCENARIO = Path(__file__).parents[1] / "scenarios" / "fig05_solenoid_force.toml"


def _winding_sum(z: float, integrand, n: int = 96) -> float:
    """Dense Gauss-Legendre sum of a single-loop quantity over the coil's winding."""
    xr, wr = np.polynomial.legendre.leggauss(n)
    R1, R2, Lc = COIL.inner_radius, COIL.outer_radius, COIL.length
    R = 0.5 * (R1 + R2) + 0.5 * (R2 - R1) * xr
    zc = 0.5 * Lc * xr
    density = COIL.turns / (Lc * (R2 - R1))
    vals = integrand(R[:, None], z - zc[None, :])
    return float(density * 0.25 * (R2 - R1) * Lc * (wr[:, None] * wr[None, :] * vals).sum())


# ---------------------------------------------------------------------------------------------
# fields


@pytest.mark.parametrize("z", [0.0, 0.007, 0.02, -0.035, 0.06, 0.15])
def test_axial_field_equals_sum_of_loops(z: float) -> None:
    def loop(R, dz):
        return mu_0 * R**2 / (2.0 * (R**2 + dz**2) ** 1.5)

    ref = _winding_sum(z, loop)
    assert float(axial_field(z, COIL)) == pytest.approx(ref, rel=1e-9, abs=0.0)


def test_axial_field_against_scipy_dblquad() -> None:
    # an adaptive quadrature independent of Gauss-Legendre, at one point inside the coil
    R1, R2, Lc = COIL.inner_radius, COIL.outer_radius, COIL.length
    z = 0.011
    val, _ = dblquad(lambda zz, R: mu_0 * R**2 / (2.0 * (R**2 + (z - zz) ** 2) ** 1.5),
                     R1, R2, -Lc / 2, Lc / 2, epsabs=0.0, epsrel=1e-13)
    ref = val * COIL.turns / (Lc * (R2 - R1))
    assert float(axial_field(z, COIL, current=1.0)) == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("z", [0.0, 0.013, 0.02, -0.041, 0.09])
def test_axial_field_second_derivative(z: float) -> None:
    def loop_d2(R, dz):
        return mu_0 * R**2 / 2.0 * (12.0 * dz**2 - 3.0 * R**2) / (R**2 + dz**2) ** 3.5

    ref = _winding_sum(z, loop_d2)
    scale = float(np.max(np.abs(axial_field_d2(np.linspace(-0.1, 0.1, 201), COIL))))
    assert float(axial_field_d2(z, COIL)) == pytest.approx(ref, rel=1e-9, abs=1e-12 * scale)


def test_loop_formulas_against_magpylib() -> None:
    magpy = pytest.importorskip("magpylib")
    a, i = 0.02, 2.5
    loop = magpy.current.Circle(diameter=2 * a, current=i)
    pts = np.array([[0.004, 0.0, 0.01], [0.011, 0.0, -0.03], [0.03, 0.0, 0.005],
                    [0.0, 0.0, 0.02]])
    Bz = magpy.getB(loop, pts)[:, 2]
    np.testing.assert_allclose(loop_field_z(pts[:, 0], pts[:, 2], a, i), Bz, rtol=1e-10)


def test_flux_equals_face_integral_of_Bz() -> None:
    # the exact model's closed-form face integral (mutual inductance = flux through a disk)
    # against the literal route: the loop field Bz(r, z) integrated over the face's radius
    r1, r2 = MAGNET.inner_diameter / 2, MAGNET.outer_diameter / 2
    xr, wr = np.polynomial.legendre.leggauss(40)
    r = 0.5 * (r1 + r2) + 0.5 * (r2 - r1) * xr
    for a, dz in ((0.015, 0.0), (0.03, 0.017), (0.022, -0.06)):
        ring = float(0.5 * (r2 - r1) * np.sum(wr * loop_field_z(r, dz, a) * 2 * np.pi * r))
        closed = float(loop_mutual_inductance(r2, a, dz) - loop_mutual_inductance(r1, a, dz))
        assert closed == pytest.approx(ring, rel=1e-12)


def test_exact_model_converged_and_fast() -> None:
    z = np.linspace(-0.15, 0.15, 41)
    n_r, n_z = quadrature_orders(COIL, MAGNET)
    ref = face_field(z, COIL, MAGNET, "exact", orders=(2 * n_r, 2 * n_z))
    val = face_field(z, COIL, MAGNET, "exact")
    err = np.max(np.abs(val - ref)) / np.max(np.abs(ref))
    assert err < 1e-9  # measured 4e-15 at the default orders (half orders: 6e-9)
    pair = SolenoidPair(COIL, MAGNET, 0.083, 3.0, model="exact")
    x = np.linspace(-0.12, 0.12, 500)
    pair.force(x[:5])  # warm the quadrature cache
    t0 = time.perf_counter()
    pair.force(x)
    assert time.perf_counter() - t0 < 1.0  # measured 0.2 s


def test_corrected_model_is_second_order_in_face_radius() -> None:
    # for a thin ring the correction's error falls like r^4 while the on-axis one like r^2
    errs = {}
    for d2 in (0.004, 0.008):
        m = MagnetGeometry(inner_diameter=0.0, outer_diameter=d2)
        z = np.array([0.0, 0.015, 0.03])
        ex = face_field(z, COIL, m, "exact")
        errs[d2] = (np.max(np.abs(face_field(z, COIL, m, "on_axis") - ex)),
                    np.max(np.abs(face_field(z, COIL, m, "corrected") - ex)))
    assert errs[0.008][0] / errs[0.004][0] == pytest.approx(4.0, rel=0.05)
    assert errs[0.008][1] / errs[0.004][1] == pytest.approx(16.0, rel=0.1)


# ---------------------------------------------------------------------------------------------
# forces: docs/physics.md's numbers


def _pair(d: float, model: str = "on_axis", current: float = 3.0) -> SolenoidPair:
    return SolenoidPair(COIL, MAGNET, d, current, model=model)


def test_pair_d75_single_peak() -> None:
    x = np.linspace(-0.12, 0.12, 2401)
    F = _pair(0.075).force(x)
    assert x[np.argmax(F)] == pytest.approx(0.0, abs=1e-4)
    assert F.max() == pytest.approx(18.0, rel=0.02)  # measured 18.050 N
    assert classify_force_shape(x, F) == "SPF"


def test_pair_d83_quasi_constant() -> None:
    x = np.linspace(-0.12, 0.12, 2401)
    F = _pair(0.083).force(x)
    f0 = float(_pair(0.083).force(0.0))
    assert f0 == pytest.approx(15.0, rel=0.02)  # measured 15.040 N
    flat = F[np.abs(x) < 0.012]
    assert (flat.max() - flat.min()) / f0 < 0.02  # measured 1.9 %
    k = np.argmin(F)
    assert F[k] == pytest.approx(-11.3, rel=0.02)  # measured -11.314 N at |x| = 66.5 mm
    assert abs(x[k]) == pytest.approx(0.066, abs=0.0015)
    assert classify_force_shape(x, F) == "QCF"


def test_pair_d92_double_peak() -> None:
    x = np.linspace(-0.12, 0.12, 2401)
    F = _pair(0.092).force(x)
    k = np.argmax(F)
    assert F[k] == pytest.approx(13.2, rel=0.02)  # measured 13.176 N at |x| = 17.7 mm
    assert abs(x[k]) == pytest.approx(0.0177, abs=0.0005)
    assert float(_pair(0.092).force(0.0)) == pytest.approx(11.7, rel=0.02)  # 11.664 N
    assert classify_force_shape(x, F) == "DPF"


def test_pair_formula_sign_and_symmetry() -> None:
    x = np.linspace(-0.1, 0.1, 101)
    p = _pair(0.083)
    # docs/physics.md: F(x) = F_x(x - d/2) - F_x(x + d/2), overall sign: centre force positive
    raw = single_coil_force(x - 0.0415, COIL, MAGNET) - single_coil_force(x + 0.0415, COIL,
                                                                           MAGNET)
    np.testing.assert_allclose(p.force(x), -3.0 * raw, rtol=1e-13)
    assert float(p.force(0.0)) > 0
    np.testing.assert_allclose(p.force(x), p.force(-x), rtol=1e-10)
    s = SolenoidPair.single(COIL, MAGNET, 3.0)
    np.testing.assert_allclose(s.force(x), -s.force(-x), rtol=1e-10, atol=1e-12)
    assert float(s.force(0.02)) > 0  # M below the (upper) coil is pulled up
    flipped = SolenoidPair(COIL, MAGNET, 0.083, 3.0, sign=-1.0)
    np.testing.assert_allclose(flipped.force(x), -p.force(x))


@pytest.mark.parametrize("model", ["on_axis", "corrected", "exact"])
def test_force_linear_in_current_and_magnet_area(model: str) -> None:
    x = np.array([-0.05, 0.0, 0.013, 0.07])
    F1 = _pair(0.083, model, 1.0).force(x)
    np.testing.assert_allclose(_pair(0.083, model, 3.7).force(x), 3.7 * F1, rtol=1e-12)
    if model == "on_axis":  # on the axis the force is exactly proportional to d2^2 - d1^2
        m2 = MagnetGeometry(outer_diameter=0.026)
        F2 = SolenoidPair(COIL, m2, 0.083, 1.0).force(x)
        np.testing.assert_allclose(F2, F1 * (0.026**2 - 0.008**2) / (0.022**2 - 0.008**2))


# ---------------------------------------------------------------------------------------------
# the three models against magpylib (an independent field, force and meshing code)

X_CHECK = [0.0, 0.012, 0.025, 0.066, 0.085]  # away from the zero crossings near |x| = 45 mm


def _magpy_pair(magpy, d: float, current: float, n_r: int = 8, n_z: int = 16):
    """The pair as Gauss-Legendre-weighted Circle loops over each winding (magpylib z = model
    Y, down); the upper coil (z = -d/2) carries +current, the lower one -current."""
    xr, wr = np.polynomial.legendre.leggauss(n_r)
    xz, wz = np.polynomial.legendre.leggauss(n_z)
    R = 0.5 * (COIL.inner_radius + COIL.outer_radius) + 0.5 * (
        COIL.outer_radius - COIL.inner_radius) * xr
    loops = []
    for zc, i in ((-d / 2, current), (d / 2, -current)):
        for a, w_a in zip(R, wr):
            for z, w_z in zip(zc + 0.5 * COIL.length * xz, wz):
                loops.append(magpy.current.Circle(diameter=2 * a, current=i * COIL.turns
                                                  * w_a * w_z / 4, position=(0, 0, z)))
    return magpy.Collection(*loops)


def _magpy_magnet(magpy, x: float):
    return magpy.magnet.CylinderSegment(
        dimension=(MAGNET.inner_diameter / 2, MAGNET.outer_diameter / 2, MAGNET.length, 0, 360),
        polarization=(0, 0, MAGNET.remanence), position=(0, 0, x))


@pytest.fixture(scope="module")
def magpylib_forces() -> dict[float, float]:
    """Upward force (N) on the meshed ring magnet (getFT, 1000 cells) at X_CHECK, d = 83 mm."""
    magpy = pytest.importorskip("magpylib")
    coils = _magpy_pair(magpy, 0.083, 3.0)
    out = {}
    for x in X_CHECK:
        F, _ = magpy.getFT(coils, _magpy_magnet(magpy, x), meshing=1000)
        out[x] = -float(np.asarray(F)[2])  # magpylib z points down (model Y)
    return out


@pytest.mark.parametrize(("model", "tol"), [("exact", 1e-3), ("corrected", 0.02),
                                            ("on_axis", 0.08)])
def test_models_against_magpylib(magpylib_forces, model: str, tol: float) -> None:
    p = _pair(0.083, model)
    ref = np.array([magpylib_forces[x] for x in X_CHECK])
    err = np.abs(p.force(np.array(X_CHECK)) - ref) / np.abs(ref)
    # measured (x = 0, 12, 25, 66, 85 mm): exact <= 1.3e-5 (the magpylib mesh's own error;
    # the reaction on finer loops agrees to 1e-6), corrected <= 7.4e-3, on-axis <= 4.9 %
    # (the on-axis model is 18 % off near the zero crossing and 8.7 % at 100 mm)
    assert np.all(err < tol), dict(zip(X_CHECK, err))
    if model == "on_axis":
        assert np.max(err) > 0.02  # the on-axis model really is a few per cent off


def test_exact_against_magpylib_reaction_on_coils() -> None:
    # Newton's third law: the force on the coils' loops in the magnet's analytic field
    magpy = pytest.importorskip("magpylib")
    x = 0.025
    F, _ = magpy.getFT(_magpy_magnet(magpy, x), _magpy_pair(magpy, 0.083, 3.0), meshing=1024)
    on_magnet_up = float(np.asarray(F)[2])  # = -(force on the magnet, z down) = upward force
    assert float(_pair(0.083, "exact").force(x)) == pytest.approx(on_magnet_up, rel=1e-4)


# ---------------------------------------------------------------------------------------------
# switching

TAU = COIL.inductance / COIL.resistance


def test_rise_time_constant_and_continuity() -> None:
    P, D = 1.0, 0.5  # tau = 3.6 ms: each half-period settles completely
    assert current_fraction(TAU, P, D, TAU) == pytest.approx(1 - math.exp(-1), rel=1e-12)
    assert float(current_fraction_array(TAU, P, D, TAU)) == pytest.approx(0.6321205588, rel=1e-9)
    eps = 1e-12
    for t_sw in (0.0, D * P, P, P + D * P, 7 * P):
        left = float(current_fraction_array(t_sw - eps, P, D, TAU))
        right = float(current_fraction_array(t_sw + eps, P, D, TAU))
        assert abs(left - right) < 1e-8  # no jumps: the inductance keeps i continuous
    assert float(current_fraction_array(D * P + TAU, P, D, TAU)) == pytest.approx(
        math.exp(-1), rel=1e-6)


def test_fast_switching_matches_ode_and_reaches_periodic_state() -> None:
    P, D = 3 * TAU, 0.3  # fast enough that the current never settles

    def rhs(t, i):
        on = (t % P) < D * P
        return [((1.0 if on else 0.0) - i[0]) / TAU]

    edges = np.sort(np.concatenate([np.arange(0, 12) * P, np.arange(0, 12) * P + D * P]))
    t = np.linspace(0, 12 * P, 601)
    sol = solve_ivp(rhs, (0, 12 * P), [0.0], t_eval=t, rtol=1e-11, atol=1e-13,
                    max_step=P / 50, first_step=1e-7)
    assert edges.size > 0
    np.testing.assert_allclose(current_fraction_array(t, P, D, TAU), sol.y[0], atol=2e-6)
    # periodic steady state: i(t + P) = i(t) after the transient, and the carried-over current
    # c_inf = b (1 - a)/(1 - a b) is a fixed point of one period
    late = np.linspace(60 * P, 61 * P, 50)
    np.testing.assert_allclose(current_fraction_array(late + P, P, D, TAU),
                               current_fraction_array(late, P, D, TAU), atol=1e-12)
    a, b = math.exp(-D * P / TAU), math.exp(-(1 - D) * P / TAU)
    c_inf = b * (1 - a) / (1 - a * b)
    assert float(current_fraction_array(80 * P, P, D, TAU)) == pytest.approx(c_inf, rel=1e-9)


@given(t=st.floats(-1.0, 50.0), period=st.floats(1e-3, 2.0), duty=st.floats(0.01, 0.99),
       tau=st.floats(1e-4, 0.5))
def test_numba_equals_numpy(t: float, period: float, duty: float, tau: float) -> None:
    v = current_fraction(t, period, duty, tau)
    assert v == pytest.approx(float(current_fraction_array(t, period, duty, tau)),
                              rel=1e-12, abs=1e-15)
    assert 0.0 <= v <= 1.0


def test_force_with_switching() -> None:
    p = SolenoidPair(COIL, MAGNET, 0.083, 3.0, switching="square", period=0.1, duty=0.4)
    t = np.array([0.0, 0.5 * TAU, 0.02, 0.05, 0.099])
    np.testing.assert_allclose(p.current(t), 3.0 * current_fraction_array(t, 0.1, 0.4, TAU))
    np.testing.assert_allclose(p.force(0.01, t), p.current(t) / 3.0 * p.static_force(0.01))
    assert float(p.force(0.01, 0.0)) == 0.0
    steady = SolenoidPair(COIL, MAGNET, 0.083, 3.0)
    np.testing.assert_allclose(steady.current(t), 3.0)
    np.testing.assert_allclose(steady.force(0.01, t), steady.static_force(0.01))


# ---------------------------------------------------------------------------------------------
# shapes


def test_classify_synthetic_shapes() -> None:
    x = np.linspace(-1, 1, 801)
    assert classify_force_shape(x, np.exp(-((x / 0.3) ** 2))) == "SPF"
    assert classify_force_shape(x, np.exp(-((x / 0.4) ** 8))) == "QCF"
    dp = np.exp(-(((x - 0.3) / 0.2) ** 2)) + np.exp(-(((x + 0.3) / 0.2) ** 2))
    assert classify_force_shape(x, dp) == "DPF"
    assert classify_force_shape(x, 2 * x + 0.1) == "OLF"
    assert classify_force_shape(x, x * np.exp(-((x / 0.3) ** 2))) == "OLF"
    assert classify_force_shape(x, -np.exp(-((x / 0.3) ** 2))) == "SPF"  # the sign is free


def test_classify_single_coil() -> None:
    s = SingleCoil(COIL, MAGNET, 3.0)
    x = np.linspace(-0.12, 0.12, 481)
    assert classify_force_shape(x, s.force(x)) == "OLF"
    seg = np.linspace(-0.01, 0.01, 81)
    assert classify_force_shape(seg, s.force(seg)) == "OLF"
    lobe = np.linspace(0.0, 0.12, 241)
    assert classify_force_shape(lobe, s.force(lobe)) == "SPF"


# ---------------------------------------------------------------------------------------------
# scenarios and validation


def test_from_scenario() -> None:
    sc = Scenario().replace(**{"coils.current": 2.0, "coils.distance": 0.092,
                               "coils.center": 0.3, "coils.model": "corrected"})
    p = SolenoidPair.from_scenario(sc)
    assert (p.current_amplitude, p.distance, p.model, p.center) == (2.0, 0.092, "corrected", 0.3)
    assert float(p.force_on_M(0.3 + 0.0177)) == pytest.approx(float(p.force(0.0177)))
    assert float(p.force(0.0)) == pytest.approx(2.0 / 3.0 * float(
        SolenoidPair(COIL, MAGNET, 0.092, 3.0, model="corrected").force(0.0)))


@pytest.mark.parametrize(("key", "value", "words"), [
    ("coils.coil.turns", -5, "'coils.coil.turns' = -5"),
    ("coils.magnet.outer_diameter", 0.031, "'coils.magnet.outer_diameter' = 0.031"),
    ("coils.magnet.outer_diameter", 0.030, "coil bore"),
    ("coils.distance", 0.039, "'coils.distance' = 0.039"),
    ("coils.magnet.inner_diameter", 0.022, "'coils.magnet.inner_diameter' = 0.022"),
    ("coils.coil.inner_radius", 0.031, "'coils.coil.inner_radius' = 0.031"),
    ("coils.current", -1.0, "'coils.current' = -1.0"),
])
def test_bad_coils_rejected(key: str, value: float, words: str) -> None:
    with pytest.raises(ScenarioError, match="scenario key") as info:
        Scenario().replace(**{"coils.enabled": True, key: value})
    assert words in str(info.value)


def test_validate_coils_directly() -> None:
    # scenario.py's generic checks may catch the sign first; validate_coils must catch it too
    from dataclasses import replace

    c = Scenario().coils
    validate_coils(c)
    bad = replace(c, coil=replace(c.coil, turns=-5))
    with pytest.raises(ScenarioError, match=r"scenario key 'coils.coil.turns' = -5: must be > 0"):
        validate_coils(bad)
    with pytest.raises(ScenarioError, match="overlap"):
        validate_coils(replace(c, distance=0.02))


def test_fig05_scenario_and_study(tmp_path: Path) -> None:
    sc = load_scenario(SCENARIO, overrides={"study.options.points": 121,
                                            "study.options.compare_exact": False})
    assert sc.study.kind == "solenoid_force"
    assert list(sc.study.options["distances"]) == [0.075, 0.083, 0.092]
    from pendulab.actuator_figures import solenoid_force_study

    paths = solenoid_force_study(sc, tmp_path)
    assert all(p.exists() and p.stat().st_size > 0 for p in paths)
    assert sum(p.suffix == ".png" for p in paths) == 5
    summary = (tmp_path / f"{sc.name}_summary.csv").read_text().splitlines()
    shapes = [line.split(",")[3] for line in summary[1:4]]
    assert shapes == ["SPF", "QCF", "DPF"]


@pytest.mark.parametrize("model", ["on_axis", "corrected"])
def test_compiled_kernel_equals_numpy(model: str) -> None:
    x = np.linspace(-0.1, 0.1, 17)
    pair = SolenoidPair(COIL, MAGNET, 0.092, 2.5, switching="square", period=0.02, duty=0.3,
                        model=model, sign=-1.0)
    single = SolenoidPair.single(COIL, MAGNET, 1.5, model=model)
    for act, t in ((pair, 0.0137), (single, 0.0)):
        p = act.kernel_params()
        got = np.array([solenoid_force_kernel(float(xi), t, p) for xi in x])
        np.testing.assert_allclose(got, act.force(x, t), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="exact"):
        SolenoidPair(model="exact").kernel_params()


def test_dataclass_replace_keeps_fields() -> None:
    from dataclasses import replace

    p = SolenoidPair(COIL, MAGNET, 0.092, 2.5, model="corrected", center=0.1)
    q = replace(p, model="on_axis")
    assert (q.current_amplitude, q.distance, q.model, q.center) == (2.5, 0.092, "on_axis", 0.1)
    assert p.with_model("on_axis") == q
