"""Time of a 100 x 100 lambda1 map (omega x f0) of fig09_bifurcation on the Dask executor.

    .venv/bin/python benchmarks/parameter_map_speed.py [--rows 2] [--cols 6] [--workers 2]
                                                       [--project 2,8,32,100]

What ``pendulab sweep fig09_bifurcation --param excitation.omega --param2 excitation.f0
--values 7.9:9.0:100 --values2 0.036:0.056:100 --lyapunov --executor dask://...`` computes:
one continuation chain along omega per f0 value, each point a stroboscopic run of the
scenario's periods and lambda1 over the recorded window. A slice (``--rows`` f0 values x
``--cols`` omegas, spread over the grid) runs through ``run_sweep`` on a Dask LocalCluster of
``--workers`` single-threaded worker processes; the printed projection scales its time per
point to the 10 000 points on N workers. The chains are independent, so the map scales to as
many workers as it has chains (100) and no further; worker start-up is measured separately
and counted once.
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

from pendulab import load_scenario
from pendulab.analysis.orbit_diagram import OrbitContext, orbit_chains, orbit_point
from pendulab.analysis.sweep import run_sweep

SCENARIO = "fig09_bifurcation"
OMEGAS = np.linspace(7.9, 9.0, 100)
"""rad/s: the Fig. 9 range."""
AMPLITUDES = np.linspace(0.036, 0.056, 100)
"""m: the slider amplitude f0 around the paper's 0.046 m."""


def main() -> int:
    import distributed

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=2, help="f0 values of the slice")
    ap.add_argument("--cols", type=int, default=6, help="omegas of each row of the slice")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--project", default="2,8,32,100", help="worker counts to project to")
    args = ap.parse_args()
    rows = AMPLITUDES[np.linspace(0, AMPLITUDES.size - 1, args.rows).round().astype(int)]
    cols = OMEGAS[np.linspace(0, OMEGAS.size - 1, args.cols).round().astype(int)]
    ctx = OrbitContext(load_scenario(SCENARIO), lyapunov=1, lyapunov_checks=())
    chains = orbit_chains("excitation.omega", list(cols), param2="excitation.f0",
                          values2=list(rows))
    n_points = sum(len(c) for c in chains)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with (
            distributed.LocalCluster(n_workers=args.workers, processes=True,
                                     threads_per_worker=1, dashboard_address=None,
                                     silence_logs=logging.ERROR) as cluster,
            distributed.Client(cluster) as client,
        ):
            # one tiny point per worker: imports and numba cache loading, not map time
            short = OrbitContext(load_scenario(SCENARIO, {"sweep.periods": 4,
                                                          "sweep.record_from": 2,
                                                          "lyapunov.transient": 0.2}),
                                 lyapunov=1, lyapunov_checks=())
            warm = orbit_chains("excitation.omega", list(8.2 + 0.01 * np.arange(args.workers)),
                                continuation=False)
            run_sweep(orbit_point, warm, Path(tmp) / "warm", context=short, executor=client,
                      progress=False)
            startup = time.perf_counter() - t0
            t1 = time.perf_counter()
            run_sweep(orbit_point, chains, Path(tmp) / "map", context=ctx, executor=client,
                      progress=False)
            wall = time.perf_counter() - t1
    per_point = wall * args.workers / n_points  # worker-seconds per point
    total = OMEGAS.size * AMPLITUDES.size
    print(f"slice {args.rows} x {args.cols} = {n_points} points of the 100 x 100 lambda1 map "
          f"on {args.workers} Dask workers: {wall:.1f} s ({per_point:.2f} worker-s per point; "
          f"cluster start-up and cache loading {startup:.1f} s)")
    for n in (int(x) for x in args.project.split(",")):
        usable = min(n, AMPLITUDES.size)  # one chain per f0 value
        t = per_point * total / usable + startup
        print(f"projected 100 x 100 map on {n:4d} workers: {t:8.0f} s ({t / 3600:.2f} h)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
