"""Cost of the rig kernel's hot functions, ns per call, on a fixed set of taut Fig. 9 states.

    .venv/bin/python benchmarks/kernel_cost.py [--repeats 200] [--states 400]

The states are the reference trajectory of ``fig09_bifurcation`` (its own initial state,
20 s, every 0.05 s: taut cable, the motion an orbit diagram integrates). Each function is
called from a compiled loop over all states, ``--repeats`` times, and the best of 5 rounds is
reported, so the numbers are the functions' own cost, not numba's Python dispatch:

* ``rhs``: ``kernel.rhs`` (what every Runge-Kutta stage calls);
* ``jacobian``: ``kernel.jacobian`` (8 x 8, every stage of the Lyapunov QR loop);
* ``events``: ``kernel.events`` (every accepted step, every Brent iteration);
* ``rhs_tangent``: ``kernel.rhs_tangent`` with 8 tangent vectors.

Two columns for the kernel: its reference path (what ``simulate`` runs) and its analysis path
(``p[ANALYSIS_PATH] = 1``: what the orbit diagrams, sections and exponents run, see
``kernel.taut_qdd``). A module of the same equations given with ``--compare MODULE`` (a dotted
name with ``rhs``, ``events``, ``jacobian``, ``rhs_tangent`` of the same signatures) is timed
alongside on the reference parameter vector; that is how the numbers of the former
``analysis/rig_system`` were measured before it was folded into the kernel:

    git worktree add --detach /tmp/base 9ce4905   # the last commit with analysis/rig_system.py
    cp benchmarks/kernel_cost.py /tmp/base/benchmarks/   # then, in /tmp/base with its own venv:
    .venv/bin/python benchmarks/kernel_cost.py --compare pendulab.analysis.rig_system
"""

from __future__ import annotations

import argparse
import importlib
import time

import numpy as np
from numba import njit
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.parameters import pack

import pendulab

SCENARIO = "fig09_bifurcation"


def taut_states(n_states: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, y, p): ``n_states`` samples of the Fig. 9 reference run and its parameter vector."""
    sc = pendulab.load_scenario(SCENARIO, {"simulation.t_end": 20.0,
                                           "simulation.dt_output": 0.05})
    ds = pendulab.simulate(sc)
    names = ("l1", "l2", "phi1", "phi2", "l1_dot", "l2_dot", "phi1_dot", "phi2_dot")
    y = np.stack([ds[v].values for v in names], axis=1)[:n_states]
    t = ds["time"].values[:n_states]
    return np.ascontiguousarray(t), np.ascontiguousarray(y), pack(sc).p


def _loops(mod):
    """Compiled timing loops over ``mod``'s functions (one specialisation per module)."""
    rhs, events, jacobian = mod.rhs, mod.events, mod.jacobian
    rhs_tangent = getattr(mod, "rhs_tangent", None)

    @njit(error_model="numpy")
    def loop_rhs(ts, ys, p, reps):
        d = np.empty(8)
        acc = 0.0
        for _ in range(reps):
            for i in range(ts.size):
                rhs(ts[i], ys[i], p, 0, d)
                acc += d[4]
        return acc

    @njit(error_model="numpy")
    def loop_events(ts, ys, p, reps):
        g = np.ones(K.N_EVENTS)
        acc = 0.0
        for _ in range(reps):
            for i in range(ts.size):
                events(ts[i], ys[i], p, 0, g)
                acc += g[2]
        return acc

    @njit(error_model="numpy")
    def loop_jacobian(ts, ys, p, reps):
        J = np.empty((8, 8))
        acc = 0.0
        for _ in range(reps):
            for i in range(ts.size):
                jacobian(ts[i], ys[i], p, J)
                acc += J[4, 0]
        return acc

    @njit(error_model="numpy")
    def loop_tangent(ts, ys, p, reps):
        k = 8
        Y = np.zeros(8 + 8 * k + 1)
        for a in range(8):
            Y[8 + a * k + a] = 1.0
        d = np.empty(Y.size)
        acc = 0.0
        for _ in range(reps):
            for i in range(ts.size):
                Y[:8] = ys[i]
                rhs_tangent(ts[i], Y, p, 0, d)
                acc += d[20]
        return acc

    return {"rhs": loop_rhs, "jacobian": loop_jacobian, "events": loop_events,
            "rhs_tangent": loop_tangent if rhs_tangent is not None else None}


def ns_per_call(loop, ts, ys, p, reps: int, rounds: int = 5) -> float:
    """Best time per call (ns) of a timing loop; NaN where the module lacks the function."""
    if loop is None:
        return float("nan")
    loop(ts, ys, p, 1)  # compile
    best = np.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        loop(ts, ys, p, reps)
        best = min(best, time.perf_counter() - t0)
    return best / (reps * ts.size) * 1e9


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--states", type=int, default=400)
    ap.add_argument("--compare", default=None, help="dotted module with the same functions")
    args = ap.parse_args()
    ts, ys, p = taut_states(args.states)
    kernel_loops = _loops(K)
    columns = [("kernel", kernel_loops, p)]
    if hasattr(P, "ANALYSIS_PATH"):
        p_analysis = p.copy()
        p_analysis[P.ANALYSIS_PATH] = 1.0
        columns.append(("kernel analysis", kernel_loops, p_analysis))
    if args.compare:
        columns.append((args.compare.rsplit(".", 1)[-1],
                        _loops(importlib.import_module(args.compare)), p))
    print(f"{ts.size} taut states of {SCENARIO}, {args.repeats} repeats, best of 5 rounds")
    print(f"{'ns per call':14s}" + "".join(f"{name:>17s}" for name, _, _ in columns))
    for fn in ("rhs", "jacobian", "events", "rhs_tangent"):
        cells = [ns_per_call(loops[fn], ts, ys, pc, args.repeats) for _, loops, pc in columns]
        print(f"{fn:14s}" + "".join(f"{c:17.0f}" for c in cells), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
