"""The numbers a bundled scenario's header states are the ones the scenario produces."""

from __future__ import annotations

import re
from importlib import resources

import numpy as np
import pytest

import pendulab


def _header(name: str) -> str:
    text = resources.files("pendulab.scenarios").joinpath(f"{name}.toml").read_text()
    return " ".join(line.lstrip("# ") for line in text.splitlines() if line.startswith("#"))


def _decimals(number: str) -> int:
    return len(number.split(".")[1]) if "." in number else 0


def test_slack_cable_header_states_the_bilateral_tension_it_produces():
    claim = re.search(r"first goes negative at t = ([0-9.]+) s and reaches its minimum of "
                      r"(-[0-9.]+) N", _header("slack_cable"))
    assert claim, "the header no longer states the bilateral tension's sign change"
    t_text, T_text = claim.groups()
    sc = pendulab.load_scenario("slack_cable", overrides={"rig.cable": "bilateral"})
    # a 10 us grid where the tension turns negative, so that the grid cannot move the
    # printed digits (the header prints ms and 10 mN)
    t_eval = np.concatenate([np.arange(0.0, 9.9, 0.01), np.arange(9.9, 10.1, 1e-5),
                             np.arange(10.1, sc.simulation.t_end, 0.01)])
    ds = pendulab.simulate(sc, t_eval=t_eval)
    assert ds.attrs["status"] == "completed"
    t, T = ds["time"].values, ds["tension"].values
    first_negative = float(t[np.argmax(T < 0.0)])
    assert round(first_negative, _decimals(t_text)) == float(t_text)
    assert round(float(T.min()), _decimals(T_text)) == float(T_text)


def _number(pattern: str, text: str) -> str:
    found = re.search(pattern, text)
    assert found, f"the header no longer states {pattern!r}"
    return found.group(1)


def _same_digits(value: float, text: str) -> bool:
    """value printed with the claim's decimals is the claim."""
    return round(value, _decimals(text)) == float(text)


def test_fig05_header_states_the_forces_the_scenario_computes():
    from scipy.optimize import minimize_scalar

    from pendulab.models.actuators.solenoid import SolenoidPair

    head = _header("fig05_solenoid_force")
    sc = pendulab.load_scenario("fig05_solenoid_force")
    x = np.linspace(-0.12, 0.12, 4801)  # 0.05 mm

    def pair(d: float, model: str = "on_axis") -> SolenoidPair:
        return SolenoidPair.from_scenario(sc.replace(**{"coils.distance": d,
                                                        "coils.model": model}))

    on_axis, exact = _number(r"d = 83 mm: ([0-9.]+) N on-axis", head), _number(
        r"N on-axis, ([0-9.]+) N exact", head)
    assert _same_digits(float(pair(0.083).static_force(0.0)), on_axis)
    assert _same_digits(float(pair(0.083, "exact").static_force(0.0)), exact)
    F75, F83, F92 = (pair(d).static_force(x) for d in (0.075, 0.083, 0.092))
    assert _same_digits(float(F75.max()), _number(r"SPF \(([0-9.]+) N at x = 0\)", head))
    assert abs(x[np.argmax(F75)]) < 1e-4
    qcf = _number(r"QCF \(([0-9.]+) N, flat", head)
    assert _same_digits(float(pair(0.083).static_force(0.0)), qcf)
    flat = F83[np.abs(x) < float(_number(r"over \|x\| < ([0-9]+) mm", head)) * 1e-3]
    assert (flat.max() - flat.min()) / flat.max() < float(
        _number(r"flat within ([0-9]+) %", head)) / 100
    # the extrema located, not read off a grid
    lobe = minimize_scalar(lambda u: float(pair(0.083).static_force(u)), bounds=(0.05, 0.08),
                           method="bounded", options={"xatol": 1e-9})
    assert _same_digits(float(lobe.fun), _number(r"lobes (-[0-9.]+) N", head))
    assert _same_digits(lobe.x * 1e3, _number(r"near \|x\| = ([0-9]+) mm", head))
    peak = minimize_scalar(lambda u: -float(pair(0.092).static_force(u)), bounds=(0.01, 0.025),
                           method="bounded", options={"xatol": 1e-9})
    assert _same_digits(-float(peak.fun), _number(r"DPF \(([0-9.]+) N at", head))
    assert _same_digits(peak.x * 1e3, _number(r"N at \|x\| = ([0-9.]+) mm,", head))
    assert float(F92.max()) == pytest.approx(-float(peak.fun), rel=1e-6)
    assert _same_digits(float(pair(0.092).static_force(0.0)),
                        _number(r"mm, ([0-9.]+) N at 0\)", head))
    # the Fig. 6 turns against the N = 700 set: the force scales with N
    weaker = [sc.coils.coil.turns / n for n in sc.study.options["turns"]]
    assert _same_digits(max(weaker), _number(r"~([0-9.]+)-[0-9.]+ times", head))
    assert _same_digits(min(weaker), _number(r"~[0-9.]+-([0-9.]+) times", head))


def test_fig07_header_states_the_shapes_the_study_measures():
    import math

    from pendulab.models.actuators.crank import CrankDrive, sine_deviation

    head = _header("fig07_crank_kinematics")
    sc = pendulab.load_scenario("fig07_crank_kinematics")
    geoms = {g["name"]: g for g in sc.study.options["geometry"]}
    keys = ("crank", "rod", "x0", "y0", "y2", "f0", "omega")

    def drive(name: str, **change) -> CrankDrive:
        g = {**{k: float(geoms[name][k]) for k in keys}, **change}
        return CrankDrive(mode="slider_sine", branch=geoms[name].get("branch", -1), **g)

    def deviation(d: CrankDrive) -> float:  # %, as the study's summary
        t = np.linspace(0.0, 3 * 2 * math.pi / d.omega, 900, endpoint=False)
        return 100 * sine_deviation(t, d.servo_state(t)[0], d.omega)[0]

    # the stand geometries take the branch alpha(0) = 0 picks: -1 for both (the study's rule)
    assert _same_digits(deviation(drive("fig07_paper")),
                        _number(r"not a sine \(([0-9.]+) % relative RMS", head))
    assert _same_digits(deviation(drive("fig07_other_branch")),
                        _number(r"nearly a sine \(([0-9.]+) %\)", head))
    assert _same_digits(deviation(drive("stand")),
                        _number(r"alpha\(t\) is then ([0-9.]+) % \(relative RMS\)", head))
    assert _same_digits(deviation(drive("stand_x0_0175")),
                        _number(r"rod nearly level\): ([0-9.]+) % at f0", head))
    assert _same_digits(deviation(drive("stand_x0_0175", f0=0.1)),
                        _number(r"\(([0-9.]+) % at 0.1 m\)", head))
    d = drive("fig07_paper")
    t = np.linspace(0.0, 3 * 2 * math.pi / d.omega, 900, endpoint=False)
    al, x2 = d.servo_state(t)[0], d.position(t)
    beta = np.unwrap(d.rod_angle(al, x2))
    assert _same_digits(float(d.rod_angle(d.servo_angle(0.0), 0.0)),
                        _number(r"slider at mid stroke \(beta = ([0-9.]+) rad", head))
    assert _same_digits(float(beta.min()), _number(r"beta spans ([0-9.]+)-", head))
    assert _same_digits(float(beta.max()), _number(r"beta spans [0-9.]+-([0-9.]+) rad", head))


def test_fig08_header_states_the_forcing_tension_swing():
    head = _header("fig08_friction")
    sc = pendulab.load_scenario("fig08_friction")
    swing = sc.rig.M * sc.excitation.f0 * sc.excitation.omega ** 2  # M's share of M X0''
    assert _same_digits(swing, _number(r"M f0 w\^2 ~ ([0-9.]+) N", head))
    # the two-pulley capacity at T0 = M g, chord factors at most sqrt 2 each (phi1 >= 0)
    capacity = max(sc.friction.mu) * 2 * np.sqrt(2) * sc.rig.M * sc.rig.g
    assert _same_digits(capacity, _number(r"sqrt 2\) M g = ([0-9.]+) N", head))
    lugre = pendulab.load_scenario("fig08_friction:lugre").friction
    presliding = float(_number(r"presliding displacement ([0-9]+) um", head)) * 1e-6
    assert lugre.sigma0 == pytest.approx(lugre.static_ratio * max(lugre.mu) / presliding,
                                         rel=1e-12)
    assert float(_number(r"presliding displacement [0-9]+ um: sigma0 = mu_s / ([0-9e.-]+) m",
                         head)) == pytest.approx(presliding, rel=1e-12)
    assert lugre.sigma1 == float(_number(r"sigma1 = ([0-9.]+) s/m", head))


def test_fig09_to_11_headers_state_their_grid_and_windows():
    head9 = _header("fig09_bifurcation")
    omegas = np.linspace(7.9, 8.996, 250)
    for k in (62, 228, 230):
        assert _same_digits(float(omegas[k - 1]), _number(rf"omega_{k} = ([0-9.]+)", head9))
    for name in ("fig10_poincare_quasiperiodic", "fig11_poincare_chaotic"):
        head = _header(name)
        sc = pendulab.load_scenario(name)
        period = 2 * np.pi / sc.excitation.omega
        start = _number(r"window t = ([0-9.]+) \.\.\.", head)
        end = _number(r"window t = [0-9.]+ \.\.\. ([0-9.]+) s", head)
        # the window opens where the spectrum's transient ends, 6000 periods in (the TOML
        # rounds it to 10 ms), and closes 8000 periods in
        assert sc.lyapunov.transient == float(start)
        assert abs(6000 * period - float(start)) < 0.01
        assert _same_digits(8000 * period, end)
