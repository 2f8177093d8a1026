"""Continuation speed: the Fig. 9 rig's period-1 branch over omega = 8.0 ... 8.3 rad/s with its
bifurcations located, on the reference (target <= 30 s on 2 cores) and on each engine at its
accurate options (target <= 15 min).

Wall and CPU time are printed: on a loaded machine the CPU time (one process, one thread) is
what two idle cores would take. The reference seeds the branch from the scenario's own
transient (8000 periods at 8.168 rad/s) and continues it with exact monodromies. An engine's
branch is corrected along the reference's (:mod:`pendulab.analysis.continuation.engine_branch`:
one engine orbit every 0.1 of arclength and next to each reference event, each with a
finite-difference monodromy of 8 + 1 one-period runs, the engine locating its own events),
the runs of each monodromy on ``--workers`` processes. CPU time is this process's plus the
workers'.

``--engines NAME,...`` runs those engines' branches in full. ``--project NAME,...`` measures
only an engine's CPU cost of one one-period run (best of ``--repeat``) and projects its branch
as that cost times the runs the first fully run engine's branch took, or ``--basis-runs N``
(the same tracked orbits and events: about as many runs).

    python benchmarks/continuation_speed.py [--engines mujoco] [--project exudyn,pymunk]
        [--basis-runs N] [--workers 2] [--spacing 0.1]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import pendulab
from pendulab import progress
from pendulab.analysis.continuation.engine_map import EnginePeriodMap
from pendulab.analysis.continuation.engine_runs import ProcessRuns
from pendulab.analysis.continuation.rig import RigContinuation, continue_rig
from pendulab.validation.settings import validation_overrides

KEY, START, STOP = "excitation.omega", 8.0, 8.3


def _report(name: str, run: RigContinuation, cpu_s: float) -> None:
    b = run.branch
    print(f"{name:10s} {run.wall_s:9.1f} s wall, {cpu_s:7.1f} s CPU  {b.p.size:4d} orbits  "
          f"{run.n_maps:5d} map evaluations  status {b.status}")
    for bif in b.bifurcations:
        pair = bif.multipliers[0]
        print(f"{'':10s} {bif.kind:15s} at omega = {bif.p:.6f} rad/s, leading multiplier "
              f"{pair.real:.5f} {pair.imag:+.5f}i (|mu| = {abs(pair):.6f})")


def _per_run(scenario, backend: str, y: np.ndarray, repeat: int) -> float:
    """Best CPU time (s) of one one-period engine run from the seed's orbit."""
    emap = EnginePeriodMap(scenario, KEY, backend)
    emap.state_map(y, 8.168)  # warm the engine (imports, model build)
    cpus = []
    for _ in range(repeat):
        t0 = time.process_time()
        emap.state_map(y, 8.168)
        cpus.append(time.process_time() - t0)
    return min(cpus)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--engines", default="", help="engines whose branch runs in full")
    ap.add_argument("--project", default="", help="engines projected from one map evaluation")
    ap.add_argument("--repeat", type=int, default=2, help="best of N map evaluations")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                    help="processes for the runs of each finite-difference monodromy")
    ap.add_argument("--basis-runs", type=int, default=None,
                    help="project from this many runs (a full branch measured before)")
    ap.add_argument("--spacing", type=float, default=0.1,
                    help="arclength between tracked engine orbits")
    args = ap.parse_args()
    progress.set_enabled(False)
    sc = pendulab.load_scenario("fig09_bifurcation")
    print(f"fig09_bifurcation: period-1 branch in {KEY} over {START} ... {STOP} rad/s")
    cpu = time.process_time()
    ref = continue_rig(sc, KEY, START, STOP)
    _report("reference", ref, time.process_time() - cpu)
    j = int(np.argmin(np.abs(ref.branch.p - 8.168)))
    seed_orbit = ref.branch.y[j]
    # (engine, runs) of the first engine run in full, or the runs given
    basis = ("--basis-runs", args.basis_runs) if args.basis_runs else None
    for name in filter(None, args.engines.split(",")):
        engine_sc = sc.replace(**validation_overrides(name))
        cpu = time.process_time()
        with ProcessRuns(engine_sc, name, KEY, workers=args.workers) as runner:
            run = continue_rig(engine_sc, KEY, START, STOP, backend=name, runner=runner,
                               engine_spacing=args.spacing)
        cpu = time.process_time() - cpu + runner.worker_cpu_s
        _report(name, run, cpu)
        print(f"{'':10s} {run.n_rhs} one-period engine runs on {args.workers} workers, "
              f"{cpu / max(run.n_rhs, 1):.3f} s CPU per run (the reference branch included)")
        basis = basis if args.basis_runs else basis or (name, run.n_rhs)
    for name in filter(None, args.project.split(",")):
        per = _per_run(sc.replace(**validation_overrides(name)), name, seed_orbit, args.repeat)
        text = f"{name:10s} {per:.3f} s CPU per one-period run"
        if basis is not None:
            text += (f"; projected branch {per * basis[1] / 60:.1f} min CPU ({basis[1]} runs, "
                     f"as {basis[0]}'s)")
        print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
