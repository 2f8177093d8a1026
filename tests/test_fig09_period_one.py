"""Fig. 9's period-1 range reads period 1 in both continuation directions.

The clustering detector this replaced read 2, 14 and 16 at some of these omegas (point spreads
of 2e-5 to 5e-4 in the period features), depending on the direction of the chain."""

from __future__ import annotations

import numpy as np

from pendulab.analysis.orbit_diagram import (
    OrbitContext,
    orbit_chains,
    orbit_point,
    periods_across_chains,
)
from pendulab.scenario import load_scenario


def test_both_chains_read_period_one_over_the_period_one_range():
    ctx = OrbitContext(load_scenario("fig09_bifurcation",
                                     {"sweep.periods": 500, "sweep.record_from": 250}))
    values = [float(v) for v in np.linspace(8.02, 8.16, 6)]
    chains = orbit_chains("excitation.omega", values)
    assert len(chains) == 2  # up, then down
    omegas, periods = [], []
    for chain in chains:
        state = None
        for point in chain:
            res = orbit_point(point.params, state, ctx)
            assert res.attrs["status"] == "completed"
            omegas.append(point.params["excitation.omega"])
            periods.append(res.attrs["period"])
            state = res.final_state
    assert periods == [1] * 12
    assert periods_across_chains(omegas, periods) == dict.fromkeys(values, 1)


def test_chains_that_disagree_have_no_period():
    assert periods_across_chains([8.0, 8.1, 8.0, 8.1], [1, 2, 1, 3]) == {8.0: 1, 8.1: 0}
