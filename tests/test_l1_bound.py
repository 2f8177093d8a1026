"""The physical lower bound of l1: m1 stops against the moving pulley at
l1_min = rig.pulley_radius + rig.m1_radius, on every backend by the same rule."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

import pendulab
from pendulab.analysis.orbit_diagram import OrbitContext, orbit_point
from pendulab.backend import l1_bound
from pendulab.integrator.rig import integrate_rig
from pendulab.scenario import Scenario, ScenarioError, load_scenario

# M (2 kg) outweighs m1 (0.6 kg) without m2, excitation or friction: m1 is hauled up to the
# pulley within 0.33 s from l1 = 0.3 m
RISING = {"rig.connection": "none", "rig.M": 2.0, "excitation.f0": 0.0,
          "friction.model": "none", "initial.l1": 0.3, "initial.phi1": 0.2,
          "initial.phi2": 0.0, "initial.l2": 0.0, "simulation.t_end": 1.0}


def test_the_bound_is_the_sum_of_the_two_radii():
    rig = Scenario().rig
    assert rig.l1_min == pytest.approx(rig.pulley_radius + rig.m1_radius)
    assert rig.l1_min > 0.0
    sc = Scenario().replace(**{"rig.pulley_radius": 0.05, "rig.m1_radius": 0.03})
    assert sc.rig.l1_min == pytest.approx(0.08)
    with pytest.raises(ScenarioError, match="'initial.l1' = 0.07"):
        Scenario().replace(**{"rig.pulley_radius": 0.05, "rig.m1_radius": 0.03,
                              "initial.l1": 0.07})
    with pytest.raises(ScenarioError, match="rig.pulley_radius"):
        Scenario().replace(**{"rig.pulley_radius": -0.01})


def test_engine_rule_is_the_reference_event():
    rig = Scenario().rig
    X0 = 0.01
    assert l1_bound(rig.l1_min, 5.0, X0, False, rig) == "l1_lower_bound"
    assert l1_bound(rig.l1_min * (1 + 1e-9), 5.0, X0, False, rig) is None
    assert l1_bound(rig.l1_min * (1 + 1e-9), 5.0, X0, True, rig) is None


def test_reference_ends_where_m1_meets_the_pulley():
    sc = Scenario().replace(**RISING)
    run = integrate_rig(sc, np.linspace(0.0, 1.0, 101))
    assert run.status == "l1_lower_bound"
    assert 0.0 < run.t_final < 1.0
    # the event is located on the bound itself, not at l1 = 0
    assert run.y_final[0] == pytest.approx(sc.rig.l1_min, abs=1e-9)
    assert np.all(run.y[:, 0][np.isfinite(run.y[:, 0])] > sc.rig.l1_min)


@pytest.mark.parametrize("backend", ["reference", "mujoco", "exudyn", "pymunk"])
def test_every_backend_reports_the_lower_bound(backend):
    if backend != "reference" and importlib.util.find_spec(backend) is None:
        pytest.skip(f"{backend} is not installed")
    sc = Scenario().replace(**RISING)
    ds = pendulab.simulate(sc, backend=backend)
    assert ds.attrs["status"] == "l1_lower_bound"
    assert float(ds["l1"].min()) > sc.rig.l1_min
    assert 0.25 < float(ds["time"][-1]) < 0.4


def test_fig09_at_omega_8_ends_on_the_bound_and_leaves_a_gap():
    """Fig. 9 at omega = 8.0 from the Fig. 8 start: m1 rises to the pulley after 157 s (with
    a point pulley it circled it instead)."""
    ctx = OrbitContext(load_scenario("fig09_bifurcation",
                                     {"sweep.periods": 250, "sweep.record_from": 50}))
    res = orbit_point({"excitation.omega": 8.0}, None, ctx)
    assert res.attrs["status"] == "l1_lower_bound" and res.attrs["gap"]
    assert 150.0 < res.attrs["t_final"] < 165.0
    assert res.attrs["period"] == -1
    l1 = res.data["l1"]
    assert np.nanmin(l1) > ctx.scenario.rig.l1_min and np.isnan(l1[-1])
