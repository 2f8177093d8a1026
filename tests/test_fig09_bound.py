"""The README's Fig. 9 rows below omega = 8.0 with the physical l1 bound: from the Fig. 8 start
(fresh starts, as the upward chain makes them after every gap) each of the 24 grid omegas up to
8.0012 ends on the bound, after 42.8 s at 7.9 and 168.8 s at 8.0012 (168.9 s with the equations
before their simplification: a 169 s transient carries their last bits that far); the next, 8.0056,
runs on."""

from __future__ import annotations

import numpy as np
import pytest

from pendulab.analysis.orbit_diagram import OrbitContext, orbit_point
from pendulab.scenario import load_scenario

GRID = np.linspace(7.9, 8.996, 250)  # the scenario's sweep.values


@pytest.mark.parametrize("k, t_final", [(0, 42.8), (23, 168.8), (24, None)])
def test_fig09_grid_ends_on_the_bound_up_to_8_0012_from_the_fig8_start(k, t_final):
    sc = load_scenario("fig09_bifurcation", {"sweep.periods": 250, "sweep.record_from": 50})
    v = sc.sweep.values
    assert (v.start, v.stop, v.num) == (7.9, 8.996, 250)
    res = orbit_point({"excitation.omega": float(GRID[k])}, None, OrbitContext(sc))
    if t_final is None:
        assert res.attrs["status"] == "completed"  # 8000 periods in the full diagram
    else:
        assert res.attrs["status"] == "l1_lower_bound" and res.attrs["gap"]
        assert round(res.attrs["t_final"], 1) == t_final
