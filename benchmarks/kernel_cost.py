"""Cost of the rig kernel's hot functions, ns per call, on a fixed set of taut Fig. 9 states.

    .venv/bin/python benchmarks/kernel_cost.py [--repeats 200] [--states 400]

The states are the reference trajectory of ``fig09_bifurcation`` (its own initial state,
20 s, every 0.05 s: taut cable, the motion an orbit diagram integrates). Each function is
called from a compiled loop over all states, ``--repeats`` times, and the best of 7 rounds is
reported (thread CPU time). The loop calls each function through a first-class function type,
as the integrator does, so the numbers are the cost of one call from the integrator, not of
numba's Python dispatch nor of other processes' share of the core:

* ``rhs``: ``kernel.rhs`` (what every Runge-Kutta stage calls);
* ``jacobian``: ``kernel.jacobian`` (8 x 8, every stage of the Lyapunov QR loop);
* ``events``: ``kernel.events`` (every accepted step, every Brent iteration);
* ``rhs_tangent``: ``kernel.rhs_tangent`` with 8 tangent vectors.

Three columns for the kernel: its reference path (what ``simulate`` runs), its analysis path
(``p[ANALYSIS_PATH] = 1`` and ``kernel.analysis_rhs(p)``: what the orbit diagrams, sections
and exponents run) and the analysis path's array form (its former code, kept as the
reference of ``tests/test_kernel_speed.py``). A module of the same equations given with
``--compare MODULE`` (a dotted name with ``rhs``, ``events``, ``jacobian``, ``rhs_tangent`` of
the same signatures) is timed alongside on the reference parameter vector; that is how the
numbers of the former ``analysis/rig_system`` were measured before it was folded into the kernel:

    git worktree add --detach ../base 9ce4905   # the last commit with analysis/rig_system.py
    cp benchmarks/kernel_cost.py ../base/benchmarks/   # then, in ../base with its own venv:
    .venv/bin/python benchmarks/kernel_cost.py --compare pendulab.analysis.rig_system
"""

from __future__ import annotations

import argparse
import importlib
import time

import numpy as np
from numba import njit, types

import pendulab
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.parameters import pack

# the integrator's first-class function types; defined here so that the benchmark runs on
# trees from before the integrator moved out of backends/
RHS_TYPE = types.FunctionType(types.none(types.float64, types.float64[::1], types.float64[::1],
                                         types.int64, types.float64[::1]))
EVENTS_TYPE = RHS_TYPE

SCENARIO = "fig09_bifurcation"


def taut_states(n_states: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, y, p): ``n_states`` samples of the Fig. 9 reference run and its parameter vector."""
    sc = pendulab.load_scenario(SCENARIO, {"simulation.t_end": 20.0,
                                           "simulation.dt_output": 0.05})
    ds = pendulab.simulate(sc)
    names = ("l1", "l2", "phi1", "phi2", "l1_dot", "l2_dot", "phi1_dot", "phi2_dot")
    y = np.stack([ds[v].values for v in names], axis=1)[:n_states]
    t = ds["time"].values[:n_states]
    return np.array(t, dtype=float), np.array(y, dtype=float), pack(sc).p  # writable copies


_f8, _i8, _vec = types.float64, types.int64, types.float64[::1]
_mat = types.float64[:, ::1]
JACOBIAN_TYPE = types.FunctionType(types.none(_f8, _vec, _vec, _mat))
"""First-class type of ``jacobian(t, y, p, J)``."""
_LOOP_ARGS = (_vec, _mat, _vec, _i8)  # ts, ys, p, repeats


# Each loop calls its function through a first-class function type, as the integrator's kernel
# does (a pointer call: no inlining into the loop, which would flatter small functions).
@njit((RHS_TYPE, *_LOOP_ARGS), error_model="numpy")
def _loop_rhs(f, ts, ys, p, reps):
    d = np.empty(8)
    acc = 0.0
    for _ in range(reps):
        for i in range(ts.size):
            f(ts[i], ys[i], p, 0, d)
            acc += d[4]
    return acc


@njit((EVENTS_TYPE, *_LOOP_ARGS), error_model="numpy")
def _loop_events(f, ts, ys, p, reps):
    g = np.ones(K.N_EVENTS)
    acc = 0.0
    for _ in range(reps):
        for i in range(ts.size):
            f(ts[i], ys[i], p, 0, g)
            acc += g[2]
    return acc


@njit((JACOBIAN_TYPE, *_LOOP_ARGS), error_model="numpy")
def _loop_jacobian(f, ts, ys, p, reps):
    J = np.empty((8, 8))
    acc = 0.0
    for _ in range(reps):
        for i in range(ts.size):
            f(ts[i], ys[i], p, J)
            acc += J[4, 0]
    return acc


@njit((RHS_TYPE, *_LOOP_ARGS), error_model="numpy")
def _loop_tangent(f, ts, ys, p, reps):
    k = 8
    Y = np.zeros(8 + 8 * k + 1)
    for a in range(8):
        Y[8 + a * k + a] = 1.0
    d = np.empty(Y.size)
    acc = 0.0
    for _ in range(reps):
        for i in range(ts.size):
            Y[:8] = ys[i]
            f(ts[i], Y, p, 0, d)
            acc += d[20]
    return acc


@njit(error_model="numpy")
def _array_rhs(t, y, p, mode, dydt):
    K._rhs_analysis_arrays(t, y, p, dydt)


@njit(error_model="numpy")
def _array_jacobian(t, y, p, J):
    K._jacobian_arrays(t, y, p, J, np.empty(4))


@njit(error_model="numpy")
def _array_tangent(t, Y, p, mode, dYdt):
    # the tangent equations as they were before the shared solve: rhs, then the Jacobian
    k = (Y.size - 9) // 8
    K._rhs_analysis_arrays(t, Y[:8], p, dYdt[:8])
    J = np.empty((8, 8))
    K._jacobian_arrays(t, Y[:8], p, J, np.empty(4))
    tr = 0.0
    for i in range(8):
        tr += J[i, i]
        for c in range(k):
            acc = 0.0
            for j in range(8):
                acc += J[i, j] * Y[8 + j * k + c]
            dYdt[8 + i * k + c] = acc
    dYdt[Y.size - 1] = tr


LOOPS = {"rhs": _loop_rhs, "jacobian": _loop_jacobian, "events": _loop_events,
         "rhs_tangent": _loop_tangent}


def ns_per_call(fn: str, f, ts, ys, p, reps: int, rounds: int = 7) -> float:
    """Best time per call (ns) of ``f`` in the loop of ``fn``; NaN where f is None."""
    if f is None:
        return float("nan")
    loop = LOOPS[fn]
    loop(f, ts, ys, p, 1)  # warm up
    best = np.inf
    for _ in range(rounds):
        # CPU time of this thread, not wall time: on a shared machine the wall clock also
        # counts the time other processes held the core
        t0 = time.thread_time()
        loop(f, ts, ys, p, reps)
        best = min(best, time.thread_time() - t0)
    return best / (reps * ts.size) * 1e9


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--states", type=int, default=400)
    ap.add_argument("--compare", default=None, help="dotted module with the same functions")
    args = ap.parse_args()
    ts, ys, p = taut_states(args.states)
    names = ("rhs", "jacobian", "events", "rhs_tangent")
    columns = [("kernel", {fn: getattr(K, fn, None) for fn in names}, p)]
    if hasattr(P, "ANALYSIS_PATH"):
        p_analysis = p.copy()
        p_analysis[P.ANALYSIS_PATH] = 1.0
        # what pendulab.integrator.rig hands the integrator on this path
        # (the scenario class's own compiled form where the kernel has one)
        pick = getattr(K, "analysis_rhs", lambda _: K.rhs_analysis)
        funcs = {fn: getattr(K, fn) for fn in names} | {"rhs": pick(p_analysis)}
        columns.append(("kernel analysis", funcs, p_analysis))
        if hasattr(K, "_rhs_analysis_arrays"):
            # the analysis path's array form (temporaries per call), kept as the reference
            # its allocation-free scalar forms are tested against
            columns.append(("analysis arrays", {"rhs": _array_rhs, "jacobian": _array_jacobian,
                                                "events": K.events,
                                                "rhs_tangent": _array_tangent}, p_analysis))
    if args.compare:
        mod = importlib.import_module(args.compare)
        columns.append((args.compare.rsplit(".", 1)[-1],
                        {fn: getattr(mod, fn, None) for fn in names}, p))
    print(f"{ts.size} taut states of {SCENARIO}, {args.repeats} repeats, best of 7 rounds")
    print(f"{'ns per call':14s}" + "".join(f"{name:>17s}" for name, _, _ in columns))
    for fn in names:
        cells = [ns_per_call(fn, funcs[fn], ts, ys, pc, args.repeats) for _, funcs, pc in columns]
        print(f"{fn:14s}" + "".join(f"{c:17.0f}" for c in cells), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
