"""Two-parameter continuation of bifurcation points against closed forms: the Mathieu
equation's period-doubling curves (the characteristic values b_1(q) and a_1(q)), a fold curve
and a Neimark-Sacker curve of maps whose curves are known exactly, and the CLI's curves on the
rig."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import mathieu_a, mathieu_b

from pendulab.analysis.continuation import (
    MapValue,
    OdePeriodMap,
    continue_branch,
    continue_orbits,
)
from pendulab.analysis.continuation.two_param import CurveSettings, continue_bifurcation_curve


def _mathieu(q: float):
    def f(t, y, a):
        return np.array([y[1], -(a - 2.0 * q * math.cos(2.0 * t)) * y[0]])

    def jac(t, y, a):
        return np.array([[0.0, 1.0], [-(a - 2.0 * q * math.cos(2.0 * t)), 0.0]])

    return f, jac


def _mathieu_family(q: float) -> OdePeriodMap:
    f, jac = _mathieu(q)
    return OdePeriodMap(f, lambda a: math.pi, jac=jac, rtol=1e-10, atol=1e-12)


def _mathieu_points():
    f, jac = _mathieu(1.0)
    branch = continue_orbits(f, [0.0, 0.0], -0.3, 3.0, period=lambda a: math.pi, jac=jac,
                             ds_max=0.2)
    assert [b.kind for b in branch.bifurcations] == ["period_doubling", "period_doubling"]
    return branch.bifurcations


@pytest.mark.parametrize("which", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_mathieu_period_doubling_curve_is_the_characteristic_value(which):
    # the zero orbit doubles its period where a = b_1(q) and a = a_1(q): the curves in (a, q)
    bif = _mathieu_points()[which]
    exact = (mathieu_b, mathieu_a)[which]
    curve = continue_bifurcation_curve(_mathieu_family, bif, 1.0, 3.0,
                                       settings=CurveSettings(ds=0.1, ds_max=0.5))
    assert curve.ok and curve.kind == "period_doubling"
    assert curve.p2[0] == 1.0 and curve.p2[-1] == pytest.approx(3.0, abs=1e-12)
    assert curve.p1.size >= 5 and np.all(np.diff(curve.p2) > 0)
    assert np.abs(curve.p1 - exact(1, curve.p2)).max() < 1e-6
    # on the curve a multiplier sits at -1
    assert np.abs(curve.multipliers + 1.0).min(axis=1).max() < 1e-4


def _fold_family(q: float):
    # y -> y^2 + p + q^2: fixed points merge at p = 1/4 - q^2, y = 1/2
    def P(y, p):
        return MapValue(y**2 + p + q**2, np.array([[2.0 * y[0]]]), np.ones(1))

    return P


def test_fold_curve_of_a_map_is_exact():
    branch = continue_branch(_fold_family(0.0), np.array([0.2]), 0.0, 0.3)
    (fold,) = branch.bifurcations
    assert fold.kind == "fold"
    curve = continue_bifurcation_curve(_fold_family, fold, 0.0, 0.8)
    assert curve.ok and curve.p1.size > 3
    assert np.abs(curve.p1 - (0.25 - curve.p2**2)).max() < 1e-9
    assert np.abs(curve.y[:, 0] - 0.5).max() < 1e-6


def _ns_family(q: float):
    # a moving fixed point y* = (q, p, 0) with the linear part r R(theta) (+) 0.5 and a cubic
    # term: the pair r e^{+-i theta} crosses the unit circle where p = -q^2, at
    # kappa = cos(1 + 0.3 q)
    def P(y, p):
        r, th = math.exp(p + q**2), 1.0 + 0.3 * q
        A = np.zeros((3, 3))
        A[:2, :2] = r * np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        A[2, 2] = 0.5
        ys, e = np.array([q, p, 0.0]), np.array([0.0, 1.0, 0.0])
        d = y - ys
        dd = float(d @ d)
        M = A + 0.1 * (dd * np.eye(3) + 2.0 * np.outer(d, d))
        return MapValue(A @ d + ys + 0.1 * dd * d, M, -M @ e + e)

    return P


def test_neimark_sacker_curve_of_a_map_is_exact():
    branch = continue_branch(_ns_family(0.0), np.array([0.0, -0.3, 0.0]), -0.3, 0.3)
    (ns,) = branch.bifurcations
    assert ns.kind == "neimark_sacker"
    curve = continue_bifurcation_curve(_ns_family, ns, 0.0, 1.0)
    assert curve.ok and curve.p1.size > 3
    assert np.abs(curve.p1 + curve.p2**2).max() < 1e-9
    assert np.abs(curve.kappa - np.cos(1.0 + 0.3 * curve.p2)).max() < 1e-9
    assert np.abs(np.abs(curve.multipliers[:, 0]) - 1.0).max() < 1e-9


def test_unknown_kind_is_refused():
    from pendulab.analysis.continuation import Bifurcation

    bif = Bifurcation("cusp", 0.0, np.zeros(1), np.zeros(1, complex), True, 0)
    with pytest.raises(ValueError, match="cusp"):
        continue_bifurcation_curve(_fold_family, bif, 0.0, 1.0)


@pytest.mark.slow
def test_rig_neimark_sacker_curve_from_the_cli_matches_a_located_point(tmp_path):
    import xarray as xr

    from pendulab.analysis.continuation.rig import continue_rig
    from pendulab.cli import main
    from pendulab.scenario import load_scenario

    out = tmp_path / "c"
    assert main(["--no-progress", "continuation", "fig09_bifurcation:quick", "--param",
                 "excitation.omega", "--range", "8.195:8.21", "--second-param",
                 "excitation.f0", "--second-range", "0.046:0.047", "--follow",
                 "neimark_sacker", "-o", str(out)]) == 0
    ds = xr.load_dataset(out / "curves.nc", engine="h5netcdf")
    assert ds.attrs["curve_kinds"] == "neimark_sacker"
    assert ds.attrs["curve_status"] == "completed"
    mu = ds["multiplier_real"].values + 1j * ds["multiplier_imag"].values
    assert np.abs(np.abs(mu[:, 0]) - 1.0).max() < 1e-6
    assert ds["param2"].values[-1] == pytest.approx(0.047, abs=1e-12)
    # at the curve's end the one-parameter branch at f0 = 0.047 has its point there
    sc = load_scenario("fig09_bifurcation:quick").replace(**{"excitation.f0": 0.047})
    run = continue_rig(sc, "excitation.omega", 8.19, 8.21)
    ns = [b.p for b in run.branch.bifurcations if b.kind == "neimark_sacker"]
    assert ns[0] == pytest.approx(float(ds["param"].values[-1]), abs=1e-6)
    # the README: from 8.20337 at f0 = 0.046 m to 8.19915 rad/s at f0 = 0.047 m
    assert float(ds["param"].values[0]) == pytest.approx(8.20337, abs=1e-5)
    assert ns[0] == pytest.approx(8.19915, abs=1e-5)
    assert (out / "curves.png").stat().st_size > 0
