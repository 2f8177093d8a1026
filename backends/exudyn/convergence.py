"""Error of the Exudyn backend against step size (observed order) and cable stiffness.

Two error sources add up in the engine's world positions:

- the time discretisation of generalized-alpha (second order, so the error falls 4x per
  halving of h until it meets the next floor);
- the cable's axial compliance: the reeving system stretches by T L / EA, which moves M and m1
  by about T Ln / EA (the "stretch floor", about 5e-7 m for EA = 1e8 N on the Fig. 9 rig).

``python -m pendulab.backends.exudyn.convergence [--quick]`` prints both tables; the
function :func:`convergence_tables` returns them as lists of dicts.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

import pendulab
from pendulab.trajectory import position_error

from .backend import ExudynBackend

TIMESTEPS = ExudynBackend.TIMESTEPS

STIFFNESSES = (1e6, 1e7, 1e8, 1e9)


def _run(scenario, **options: Any):
    sc = scenario.replace(**{f"backends.exudyn.{k}": v for k, v in options.items()})
    return pendulab.simulate(sc, backend="exudyn")


def convergence_tables(scenario: str = "engine_agreement",
                       timesteps: Sequence[float] = TIMESTEPS,
                       stiffnesses: Sequence[float] = STIFFNESSES,
                       step_for_stiffness: float = 5e-5) -> dict[str, list[dict[str, float]]]:
    """Both studies on ``scenario``; the reference runs at the scenario's tolerances.

    ``timestep`` table: error against the reference, the difference to the next finer run
    and the observed order p = log2(d(h) / d(h/2)) from those differences (the
    self-convergence order, free of the stretch floor). ``stiffness`` table: error against
    the reference at h = ``step_for_stiffness`` for each EA (N), with the largest cable
    stretch the engine reports.
    """
    sc = pendulab.load_scenario(scenario)
    ref = pendulab.simulate(sc, backend="reference")
    runs = [_run(sc, timestep=h) for h in timesteps]
    rows: list[dict[str, float]] = []
    diffs = [position_error(runs[i], runs[i + 1]) for i in range(len(runs) - 1)]
    for i, (h, tr) in enumerate(zip(timesteps, runs, strict=True)):
        row = {"timestep": h, "error": position_error(tr, ref),
               "wall_time": float(tr.attrs["wall_time"]),
               "diff_to_finer": diffs[i] if i < len(diffs) else math.nan,
               "observed_order": math.nan}
        if i + 1 < len(diffs) and diffs[i + 1] > 0:
            ratio = timesteps[i] / timesteps[i + 1]
            row["observed_order"] = math.log(diffs[i] / diffs[i + 1]) / math.log(ratio)
        rows.append(row)
    stiff: list[dict[str, float]] = []
    for ea in stiffnesses:
        tr = _run(sc, timestep=step_for_stiffness, cable_stiffness=ea)
        stiff.append({"cable_stiffness": ea, "error": position_error(tr, ref),
                      "max_stretch": float(np.max(np.abs(tr["cable_stretch"].values))),
                      "wall_time": float(tr.attrs["wall_time"])})
    return {"timestep": rows, "stiffness": stiff}


def format_tables(tables: dict[str, list[dict[str, float]]], scenario: str) -> str:
    out = [f"Exudyn backend on {scenario}: largest world-position error of M, m1, m2 (m)",
           "", "step size (generalized-alpha, default cable EA):",
           f"{'h (s)':>10} {'error':>10} {'|x_h - x_h/2|':>14} {'order':>6} {'wall (s)':>9}"]
    for r in tables["timestep"]:
        out.append(f"{r['timestep']:10.1e} {r['error']:10.2e} {r['diff_to_finer']:14.2e} "
                   f"{r['observed_order']:6.2f} {r['wall_time']:9.1f}")
    out += ["", "cable axial stiffness EA (the stretch floor):",
            f"{'EA (N)':>10} {'error':>10} {'max stretch':>12} {'wall (s)':>9}"]
    for r in tables["stiffness"]:
        out.append(f"{r['cable_stiffness']:10.1e} {r['error']:10.2e} {r['max_stretch']:12.2e} "
                   f"{r['wall_time']:9.1f}")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="engine_agreement")
    ap.add_argument("--quick", action="store_true", help="the 1 s variant")
    args = ap.parse_args(argv)
    name = "engine_agreement:quick" if args.quick else args.scenario
    print(format_tables(convergence_tables(name), name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
