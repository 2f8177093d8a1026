"""A two-parameter lambda1 map on a Dask LocalCluster equals the serial map."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from pendulab import load_scenario
from pendulab.analysis.orbit_diagram import OrbitContext, orbit_chains, orbit_point
from pendulab.analysis.sweep import collect, run_sweep

distributed = pytest.importorskip("distributed")

SHORT = {"sweep.periods": 12, "sweep.record_from": 8, "lyapunov.transient": 1.0}


def test_three_by_three_lambda1_map_on_a_local_cluster_equals_the_serial_map(tmp_path):
    ctx = OrbitContext(load_scenario("fig09_bifurcation:quick", SHORT), lyapunov=1,
                       lyapunov_checks=())
    chains = orbit_chains("excitation.omega", [8.2, 8.4, 8.6], param2="excitation.f0",
                          values2=[0.04, 0.043, 0.046])
    assert sum(len(c) for c in chains) == 9
    run_sweep(orbit_point, chains, tmp_path / "serial", context=ctx, executor="serial",
              progress=False)
    # worker threads, not processes: the scheduler, the futures and the store are the same,
    # without two interpreters loading the numba cache (tests/test_sweep_cli.py runs worker
    # processes)
    with (
        distributed.LocalCluster(n_workers=2, processes=False, threads_per_worker=1,
                                 dashboard_address=None, silence_logs=logging.ERROR) as cluster,
        distributed.Client(cluster) as client,
    ):
        run_sweep(orbit_point, chains, tmp_path / "dask", context=ctx, executor=client,
                  progress=False)
    # the store orders the points by their index in the chains, whoever computed them
    a, b = collect(tmp_path / "serial"), collect(tmp_path / "dask")
    assert a.sizes["point"] == 9
    assert np.all(np.isfinite(a["lyapunov"].values))
    for var in ("excitation_omega", "excitation_f0", "l1", "state", "final_state",
                "lyapunov", "lyapunov_error"):
        np.testing.assert_array_equal(a[var].values, b[var].values)
