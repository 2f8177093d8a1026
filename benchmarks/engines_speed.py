"""Engine speed at the settings that meet the accuracy targets: simulated seconds per wall
second for every registered backend on the engine-agreement scenario (Fig. 9 rig, 5 s), with
the largest world-position error against a tight reference, all in one run.

    python benchmarks/engines_speed.py [--scenario engine_agreement] [--repeat 2]
"""

from __future__ import annotations

import argparse
import time

import pendulab
from pendulab.registry import backend_names
from pendulab.trajectory import position_error
from pendulab.validation.convergence import accurate_options


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="engine_agreement")
    ap.add_argument("--repeat", type=int, default=2, help="best of N runs")
    args = ap.parse_args()
    from pendulab import progress

    progress.set_enabled(False)
    base = pendulab.load_scenario(args.scenario)
    sim_s = base.simulation.t_end - base.simulation.t_start
    ref = pendulab.simulate(base, backend="reference")
    print(f"{args.scenario}: {sim_s:g} s simulated; reference at rtol = atol = "
          f"{base.simulation.rtol:g} ({base.simulation.integrator})")
    print(f"{'backend':10s} {'options':70s} {'wall [s]':>9s} {'sim s / wall s':>15s} "
          f"{'max pos. error [m]':>19s}")
    for name in backend_names():
        opts = accurate_options(name) if name != "reference" else {}
        sc = base.replace(**{f"backends.{name}.{k}": v for k, v in opts.items()})
        if name == "reference":
            sc = sc.replace(**{"simulation.rtol": 1.5e-6, "simulation.atol": 1.5e-6,
                               "simulation.integrator": "dopri5"})
            opts = {"rtol": 1.5e-6, "integrator": "dopri5"}
        pendulab.simulate(sc.replace(**{"simulation.t_end": base.simulation.t_start + 0.05}),
                          backend=name)  # warm caches / compilation
        walls = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            ds = pendulab.simulate(sc, backend=name)
            walls.append(time.perf_counter() - t0)
        wall = min(walls)
        err = position_error(ds, ref)
        text = ", ".join(f"{k}={v}" for k, v in opts.items())
        print(f"{name:10s} {text:70s} {wall:9.2f} {sim_s / wall:15.2f} {err:19.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
