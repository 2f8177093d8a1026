"""CrankDrive: closed-form crank-slider kinematics, both modes, the numba kernel, Fig. 7 study."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pendulab.models.actuators.crank import CrankDrive, servo_sine_slider, sine_deviation
from pendulab.models.actuators.excitation import KIND_CRANK_SERVO_SINE, KIND_SINE
from pendulab.scenario import ScenarioError, load_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "fig07_crank_kinematics.toml"

# the geometries of fig07_crank_kinematics.toml (see its header for the choices)
FIG07 = dict(crank=0.2, rod=0.4, x0=-0.1, y0=0.0, y2=-0.3, f0=0.1, omega=0.5)
Y2_STAND = 0.24 - math.sqrt(0.18**2 - 0.1**2)  # alpha(0) = 0 at x2(0) = 0 with x0 = -0.1 m
STAND = dict(crank=0.16, rod=0.18, x0=-0.1, y0=0.08, y2=Y2_STAND, f0=0.046, omega=0.5)
STAND_LEVEL = dict(STAND, x0=-0.175, y2=0.24 - math.sqrt(0.18**2 - 0.175**2))

GEOMETRIES = {
    "fig07_b-1": CrankDrive(**FIG07, branch=-1),
    "fig07_b+1": CrankDrive(**FIG07, branch=1),
    "stand_b-1": CrankDrive(**STAND, branch=-1),
    "stand_b+1": CrankDrive(**STAND, branch=1),
}


def _three_periods(omega: float, n: int = 900) -> np.ndarray:
    return np.linspace(0.0, 3 * 2 * math.pi / omega, n, endpoint=False)


# --- inverse / forward kinematics ----------------------------------------------------------


@pytest.mark.parametrize("name", GEOMETRIES)
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(u=st.floats(0.0, 1.0), which=st.integers(0, 1))
def test_forward_inverts_inverse_over_reachable_range(name: str, u: float, which: int) -> None:
    drive = GEOMETRIES[name]
    ivals = drive.reachable_intervals()
    lo, hi = ivals[which % len(ivals)]
    x2 = lo + (hi - lo) * (1e-9 + (1 - 2e-9) * u)  # open interval: the ends are dead centres
    alpha = float(drive.servo_angle(x2))
    x1 = drive.x0 - drive.crank * math.sin(alpha)
    # where the rod stands upright the forward map has a square-root branch point
    # (dx2/dalpha infinite), so 1e-16 in alpha becomes ~1e-11 in x2; skip that sliver
    assume(abs(x2 - x1) > 1e-4 * drive.rod)
    side = 1 if x2 > x1 else -1
    assert abs(float(drive.slider_position(alpha, side)) - x2) <= 1e-12
    # the angle really closes the linkage
    y1 = drive.y0 + drive.crank * math.cos(alpha)
    assert math.hypot(x2 - x1, drive.y2 - y1) == pytest.approx(drive.rod, abs=1e-13)


@pytest.mark.parametrize("name", GEOMETRIES)
def test_branch_sign_and_continuity(name: str) -> None:
    drive = GEOMETRIES[name]
    for lo, hi in drive.reachable_intervals():
        x2 = np.linspace(lo, hi, 20001)[1:-1]
        al = drive.servo_angle(x2)
        # continuous along the slider's path: no 2 pi jumps to unwrap
        np.testing.assert_array_equal(np.unwrap(al), al)
        assert np.max(np.abs(np.diff(al))) < 0.05
        x1, y1 = drive.x0 - drive.crank * np.sin(al), drive.y0 + drive.crank * np.cos(al)
        cross = (x1 - drive.x0) * (drive.y2 - drive.y0) - (y1 - drive.y0) * (x2 - drive.x0)
        assert np.all(np.sign(cross[np.abs(cross) > 1e-12]) == drive.branch)


def test_stand_alpha0_and_automatic_branch() -> None:
    auto = CrankDrive(**STAND)
    # the rod-flatter assembly is the one with alpha(0) = 0
    assert auto.branch == -1
    assert float(auto.servo_angle(0.0)) == pytest.approx(0.0, abs=1e-12)
    # the paper's eq. (23) (y0^2 dropped) is not satisfied by the exact solution for y0 != 0
    a, b, x0, y0, y2 = 0.16, 0.18, -0.1, 0.08, Y2_STAND
    al, x2 = 0.0, 0.0
    eq23 = (x0**2 + x2**2 + y2**2 + a**2 - 2 * (x0 * x2 + y0 * y2)
            + 2 * (x2 - x0) * a * math.sin(al) + 2 * (y0 - y2) * a * math.cos(al) - b**2)
    assert eq23 == pytest.approx(-y0**2, abs=1e-15)


# --- derivatives against central differences -----------------------------------------------

DYNAMIC = {  # faster than Fig. 7 so that the derivatives are O(1) and the test is sharp
    "slider_fig07": CrankDrive(**dict(FIG07, omega=7.0, theta=0.3), branch=-1),
    "slider_stand": CrankDrive(**dict(STAND, omega=8.168, theta=0.0873)),
    "servo_stand": CrankDrive(crank=0.16, rod=0.18, x0=-0.1, y0=0.08, y2=Y2_STAND,
                              mode="servo_sine", alpha_mid=0.0, alpha_amp=0.3, omega=8.168,
                              theta=0.0873),
    "servo_default": CrankDrive(crank=0.16, rod=0.18, x0=-0.1, y0=0.08, y2=0.0,
                                mode="servo_sine", alpha_mid=2.7, alpha_amp=0.4, omega=7.0),
}


@pytest.mark.parametrize("name", DYNAMIC)
def test_time_derivatives_match_central_differences(name: str) -> None:
    drive = DYNAMIC[name]
    t = np.linspace(0.0, 2.0, 101)
    h = 1e-5
    w = drive.omega
    X, Xd, Xdd = drive.state(t)
    al, ald, aldd = drive.servo_state(t)
    fd = lambda f: (f(t + h) - f(t - h)) / (2 * h)  # noqa: E731
    sX = np.max(np.abs(X)) + 1e-300
    sA = np.max(np.abs(al - np.mean(al))) + 1e-300
    # scale: amplitude times omega^k, so the 1e-7 is relative to the signal's own size
    np.testing.assert_allclose(fd(drive.position), Xd, rtol=0, atol=1e-7 * sX * w)
    np.testing.assert_allclose(fd(drive.velocity), Xdd, rtol=0, atol=1e-7 * sX * w**2)
    np.testing.assert_allclose(fd(lambda s: drive.servo_state(s)[0]), ald, rtol=0,
                               atol=1e-7 * sA * w)
    np.testing.assert_allclose(fd(drive.servo_angle_rate), aldd, rtol=0, atol=1e-7 * sA * w**2)
    np.testing.assert_allclose(drive.servo_angle_acceleration(t), aldd)
    np.testing.assert_allclose(drive.acceleration(t), Xdd)
    assert np.max(np.abs(Xdd)) > 0.1 * sX * w**2  # not trivially zero


@pytest.mark.parametrize("name", ["fig07_b-1", "stand_b-1"])
def test_kinematic_derivatives_match_central_differences(name: str) -> None:
    drive = GEOMETRIES[name]
    lo, hi = drive.reachable_intervals()[-1]
    x2 = np.linspace(lo, hi, 41)[3:-3]  # dead centres excluded: alpha' is infinite there
    h = 1e-6
    al, d1, d2 = drive.servo_angle_derivatives(x2)
    fd1 = (drive.servo_angle(x2 + h) - drive.servo_angle(x2 - h)) / (2 * h)
    fd2 = (drive.servo_angle_derivatives(x2 + h)[1]
           - drive.servo_angle_derivatives(x2 - h)[1]) / (2 * h)
    np.testing.assert_allclose(fd1, d1, rtol=1e-7, atol=1e-7 * np.max(np.abs(d1)))
    np.testing.assert_allclose(fd2, d2, rtol=1e-6, atol=1e-7 * np.max(np.abs(d2)))
    # forward map along the same angles, with the rod side of each point; away from an
    # upright rod, where dx2/dalpha is infinite (fig07 branch -1 passes one)
    gap = x2 - (drive.x0 - drive.crank * np.sin(al))
    keep = np.abs(gap) > 0.05 * drive.rod
    x2, al, d1, side = x2[keep], al[keep], d1[keep], np.sign(gap[keep])
    x, xd, xdd = drive.slider_derivatives(al, side)
    np.testing.assert_allclose(x, x2, atol=1e-11)
    fx1 = (drive.slider_position(al + h, side) - drive.slider_position(al - h, side)) / (2 * h)
    fx2 = (drive.slider_derivatives(al + h, side)[1]
           - drive.slider_derivatives(al - h, side)[1]) / (2 * h)
    np.testing.assert_allclose(fx1, xd, rtol=1e-7, atol=1e-7 * np.max(np.abs(xd)))
    np.testing.assert_allclose(fx2, xdd, rtol=1e-6, atol=1e-7 * np.max(np.abs(xdd)))
    # the chain rule ties both maps: dx2/dalpha = 1 / (dalpha/dx2)
    np.testing.assert_allclose(xd * d1, 1.0, rtol=1e-9)


# --- the two modes -----------------------------------------------------------------------


def test_slider_sine_is_exactly_the_sine_and_kernel_params() -> None:
    drive = CrankDrive(**dict(STAND, theta=0.2))
    t = np.linspace(0.0, 3.0, 50)
    np.testing.assert_array_equal(drive.position(t), 0.046 * np.sin(0.5 * t + 0.2))
    assert drive.kernel_params() == (KIND_SINE, (0.046, 0.5, 0.2))


def test_servo_sine_measures_x0_from_the_mid_position_and_inverts() -> None:
    drive = DYNAMIC["servo_stand"]
    t = np.linspace(0.0, 2.0, 201)
    al = drive.servo_state(t)[0]
    X0 = drive.position(t)
    assert float(drive.position(-drive.theta / drive.omega)) == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(X0 + drive.x_mid, drive.slider_position(al), atol=1e-15)
    # the inverse kinematics (branch chosen from the mid configuration) recovers alpha(t)
    np.testing.assert_allclose(drive.servo_angle(X0 + drive.x_mid), al, atol=1e-10)


@pytest.mark.parametrize("name", ["servo_stand", "servo_default"])
def test_numba_kernel_equals_numpy_path(name: str) -> None:
    drive = DYNAMIC[name]
    kind, prm = drive.kernel_params()
    assert kind == KIND_CRANK_SERVO_SINE and len(prm) == 11
    p = np.asarray(prm, dtype=np.float64)
    t = np.linspace(-1.0, 3.0, 97)
    got = np.array([servo_sine_slider(float(s), p) for s in t]).T
    want = np.array(drive.state(t))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


# --- shape of alpha(t): the paper's Fig. 7 claim, measured -------------------------------


def test_sine_deviation_of_alpha_for_both_geometries() -> None:
    """Numbers measured for the report; see the scenario header for the geometry choices."""
    t = _three_periods(0.5)

    def dev(drive: CrankDrive) -> float:
        return sine_deviation(t, drive.servo_state(t)[0], drive.omega)[0]

    # Fig. 7 geometry: visibly not a sine on the chosen branch, nearly one on the other
    assert dev(CrankDrive(**FIG07, branch=-1)) == pytest.approx(0.3630, abs=1e-3)
    assert dev(CrankDrive(**FIG07, branch=1)) == pytest.approx(0.0443, abs=1e-3)
    # the stand (x0 = -0.1 m assumed, alpha(0) = 0): 13 %, not "within a few percent"
    assert dev(CrankDrive(**STAND)) == pytest.approx(0.1296, abs=1e-3)
    # ... which needs the axis level with the rod: x0 = -0.175 m gives 1.7 % (3.6 % at 0.1 m)
    assert dev(CrankDrive(**STAND_LEVEL)) == pytest.approx(0.0173, abs=1e-3)
    assert dev(CrankDrive(**dict(STAND_LEVEL, f0=0.1))) == pytest.approx(0.0357, abs=1e-3)
    # a pure sine scores zero, a square-ish wave does not: the measure can fail
    assert sine_deviation(t, 0.3 * np.sin(0.5 * t + 1.0) + 2.0, 0.5)[0] < 1e-12
    assert sine_deviation(t, np.tanh(5 * np.sin(0.5 * t)), 0.5)[0] > 0.1


# --- errors ------------------------------------------------------------------------------


def test_unreachable_positions_raise_named_error() -> None:
    drive = CrankDrive(**STAND)
    with pytest.raises(ScenarioError, match=r"x2 = 0\.3 m is unreachable with crank 0\.16 m, "
                                            r"rod 0\.18 m, servo axis \(-0\.1, 0\.08\) m"):
        drive.servo_angle(np.array([0.0, 0.3]))
    # the stand's geometry cannot make the Fig. 7 stroke f0 = 0.1 m
    with pytest.raises(ScenarioError, match=r"'excitation.crank.rod' = 0\.18: slider position "
                                            r"x2 = -0\.1 m is unreachable.*excitation.f0 = 0\.1"):
        CrankDrive(**dict(STAND, f0=0.1))
    # servo_sine: at alpha = 0.2 rad the pin is 0.237 m from the rail, beyond the 0.18 m rod
    with pytest.raises(ScenarioError, match=r"'excitation.crank.alpha_amp' = 2\.5: servo angle "
                                            r"alpha = 0\.2 rad .*out of reach"):
        CrankDrive(**dict(STAND, y2=0.0), mode="servo_sine", alpha_mid=2.7, alpha_amp=2.5)
    CrankDrive(**dict(STAND, y2=0.0), mode="servo_sine", alpha_mid=2.7, alpha_amp=1.7)


def _write(tmp_path: Path, crank_table: str) -> Path:
    p = tmp_path / "bad_crank.toml"
    p.write_text('[excitation]\nkind = "crank"\nf0 = 0.05\nomega = 8.0\n'
                 f"[excitation.crank]\n{crank_table}\n")
    return p


def test_load_scenario_rejects_unreachable_geometry(tmp_path: Path) -> None:
    bad = _write(tmp_path, "crank = 0.16\nrod = 0.1\nx0 = -0.1\ny0 = 0.08\ny2 = 0.3")
    with pytest.raises(ScenarioError, match=r"scenario key 'excitation.crank.rod' = 0\.1: slider "
                                            r"position x2 = .* m is unreachable with crank "
                                            r"0\.16 m, rod 0\.1 m, servo axis \(-0\.1, 0\.08\) m"):
        load_scenario(bad)
    good = _write(tmp_path, "crank = 0.16\nrod = 0.18\nx0 = -0.1\ny0 = 0.08\ny2 = 0.0")
    assert load_scenario(good).excitation.kind == "crank"


# --- the Fig. 7 study --------------------------------------------------------------------


def test_fig07_study_writes_png_and_csv(tmp_path: Path) -> None:
    from pendulab.actuator_figures import crank_kinematics_study

    sc = load_scenario(SCENARIO)
    assert sc.study.kind == "crank_kinematics"
    paths = crank_kinematics_study(sc, tmp_path)
    assert [p.suffix for p in paths] == [".png", ".csv", ".csv"]
    assert all(p.exists() and p.stat().st_size > 0 for p in paths)
    data = np.genfromtxt(paths[1], delimiter=",", names=True)
    assert data.shape == (900,)
    assert np.diff(data["t"])[0] == pytest.approx(3 * 4 * math.pi / 900)  # ~0.042 s
    assert data["alpha_stand"][0] == pytest.approx(0.0, abs=1e-12)
    summary = np.genfromtxt(paths[2], delimiter=",", names=True, dtype=None, encoding="utf-8")
    devs = {str(r["name"]): float(r["relative_rms_from_sine"]) for r in summary}
    assert devs["fig07_paper"] > 0.3 > 0.15 > devs["stand"] > 0.1 > 0.02 > devs["stand_x0_0175"]
