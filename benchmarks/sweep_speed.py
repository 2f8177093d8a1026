"""Speed of the Fig. 9 orbit diagram on this machine, and the scipy baseline.

    .venv/bin/python benchmarks/sweep_speed.py [--quick] [--no-lyapunov] [--no-scipy]
                                               [--up-down] [--spectrum] [--project N]
                                               [--scipy-periods N]

``--quick --no-lyapunov --no-scipy`` is the short before/after measurement of a kernel change:
the one-pass diagram on 20 of the 250 omegas (every 12th), 8000 periods each. On a shared
machine its wall time swings by +-30 %; ``--cpu N`` adds the thread CPU time of the
stroboscopic map (8000 periods, fresh start) at N of those omegas in this process, which does
not count other processes' share of the cores.

1. the full diagram: 250 omega values x 8000 periods at rtol = atol = 1.5e-6 (the up pass,
   split into 2 continuation chains per core (load balance); each chain starts fresh at its
   first omega), through ``run_sweep`` with the local process executor, worker start-up and
   numba cache loading included (target <= 3 min);
2. the same with lambda1 for every omega (QR on the variational equations at the scenario's
   ``lyapunov.rtol`` over the recorded window of 2000 periods, block-spread error; no
   convergence reruns: ``pendulab sweep --lyapunov`` adds a 10x tighter rerun, about 2.5x the
   exponent cost) (target <= 10 min);
3. scipy ``solve_ivp`` RK45 with a plain-Python right-hand side (the generated equations'
   ``.py_func``, ``numpy.linalg.solve``, tanh friction; checked against
   ``pendulab.models.kernel.rhs`` first) on 2 omega values, against the compiled stroboscopic
   map on the same omegas and periods in this process: the ratio (target >= 50x).

4. the kernel's right-hand-side evaluations per second against the limit, a minimal compiled
   DOPRI5 loop over the same generated equations (``benchmarks/limit_loop.py``), both timed in
   this process (thread CPU time) on the same omegas;
5. ``--up-down``: the user's ``pendulab sweep fig09_bifurcation`` (the up and the down pass);
   ``--spectrum``: the diagram with the full 8-exponent spectrum and Kaplan-Yorke dimension;
6. ``--project N``: thread CPU time of one point (the diagram point alone, + lambda1, + the
   full spectrum) at N omegas spread over the 250, in this process, projected to the whole
   diagram on ``--workers`` cores: what the diagram costs on a quiet machine, measured on a
   loaded one (other processes' share of the cores is not in the thread's CPU time).

Prints one line per measurement and a JSON summary (``--json PATH`` writes it too).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time

import numpy as np

from pendulab import load_scenario
from pendulab.analysis.orbit_diagram import OrbitContext, orbit_point
from pendulab.analysis.stroboscopic import stroboscopic_map
from pendulab.analysis.sweep import collect, continuation_chains, run_sweep
from pendulab.models import kernel as K
from pendulab.models.generated.equations import eom_spring
from pendulab.models.parameters import pack

SCENARIO = "fig09_bifurcation"


def python_rhs(scenario):
    """Plain-Python f(t, y) of the taut rig with tanh friction (spring link, sine slider)."""
    r, f, e = scenario.rig, scenario.friction, scenario.excitation
    eom = eom_spring.py_func
    nd = 1.0 if f.normal_tension == "dynamic" else 0.0
    cs = 1.0 if f.cable_speed == "per_pulley" else 0.0
    mu1, mu2 = f.mu
    d1, d2 = f.d

    def rhs(t, y):
        ph = e.omega * t + e.theta
        X0d = e.f0 * e.omega * math.cos(ph)
        X0dd = -e.f0 * e.omega ** 2 * math.sin(ph)
        l1d = y[4]
        f1 = mu1 * math.tanh((cs * X0d + l1d) / f.eps)
        f2 = mu2 * math.tanh(l1d / f.eps)
        A, b = eom(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0d, X0dd, 0.0, f1, f2,
                   r.M, r.m1, r.m2, r.l20, r.k, r.c, r.g, r.s, r.Ln, d1, d2, nd, cs)
        qdd = np.linalg.solve(A, b)
        return np.concatenate([y[4:], qdd])

    return rhs


def check_python_rhs(scenario) -> float:
    """Largest difference between the plain-Python and the kernel's right-hand side."""
    f = python_rhs(scenario)
    p = pack(scenario).p
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(5):
        y = np.array(scenario.initial_state()) + 0.2 * rng.standard_normal(8)
        t = float(rng.uniform(0, 10))
        d = np.zeros(8)
        K.rhs(t, y, p, 0, d)
        worst = max(worst, float(np.max(np.abs(f(t, y) - d) / (1 + np.abs(d)))))
    return worst


def timed_sweep(values, lyapunov: int, workers: int,
                both_directions: bool = False) -> tuple[float, object]:
    ctx = OrbitContext(load_scenario(SCENARIO), lyapunov=lyapunov, lyapunov_checks=())
    chains = continuation_chains("excitation.omega", values, both_directions=both_directions,
                                 n_chunks=2 * workers)  # 2 chains per core: balance
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_sweep(orbit_point, chains, os.path.join(tmp, "store"), context=ctx,
                  executor="local", n_workers=workers, progress=False)
        wall = time.perf_counter() - t0
        ds = collect(os.path.join(tmp, "store")).load()
    return wall, ds


def scipy_vs_compiled(omegas, periods: int) -> list[dict]:
    from scipy.integrate import solve_ivp

    rows = []
    stroboscopic_map(load_scenario(SCENARIO), periods=2, record_from=0)  # load the caches
    for om in omegas:
        sc = load_scenario(SCENARIO, {"excitation.omega": om})
        T = 2 * math.pi / om
        t_eval = np.arange(1, periods + 1) * T
        t0, c0 = time.perf_counter(), time.thread_time()
        sol = solve_ivp(python_rhs(sc), (0.0, t_eval[-1]), np.array(sc.initial_state()),
                        method="RK45", t_eval=t_eval, rtol=sc.simulation.rtol,
                        atol=sc.simulation.atol)
        t_scipy, cpu_scipy = time.perf_counter() - t0, time.thread_time() - c0
        t0, c0 = time.perf_counter(), time.thread_time()
        res = stroboscopic_map(sc, periods=periods, record_from=0)
        t_comp, cpu_comp = time.perf_counter() - t0, time.thread_time() - c0
        # both run in this thread: the CPU-time ratio does not count other processes' share
        # of the cores, which on a loaded machine swings the wall-time ratio by 3x
        rows.append({"omega": om, "periods": periods, "scipy_s": t_scipy,
                     "scipy_nfev": int(sol.nfev), "compiled_s": t_comp,
                     "compiled_nrhs": res.n_rhs, "ratio": t_scipy / t_comp,
                     "scipy_cpu_s": cpu_scipy, "compiled_cpu_s": cpu_comp,
                     "cpu_ratio": cpu_scipy / cpu_comp,
                     "l1_last_scipy": float(sol.y[0, -1]), "l1_last_compiled": float(res.y[-1, 0])})
        print(f"omega {om}: scipy RK45 + Python RHS {t_scipy:.1f} s ({sol.nfev} RHS), "
              f"compiled {t_comp:.2f} s ({res.n_rhs} RHS): ratio {t_scipy / t_comp:.0f}x "
              f"wall, {cpu_scipy / cpu_comp:.0f}x CPU", flush=True)
    return rows


def kernel_vs_limit(omegas, periods: int) -> dict:
    """RHS evaluations per thread-CPU second of the kernel's stroboscopic map and of the limit
    loop over the same omegas and periods, in this process."""
    from limit_loop import evals_per_second

    stroboscopic_map(load_scenario(SCENARIO), periods=2, record_from=0)  # load the caches
    n_kernel = cpu_kernel = 0.0
    n_limit = cpu_limit = 0.0
    for om in omegas:
        sc = load_scenario(SCENARIO, {"excitation.omega": float(om)})
        t0 = time.thread_time()
        res = stroboscopic_map(sc, periods=periods, record_from=0)
        cpu_kernel += time.thread_time() - t0
        n_kernel += res.n_rhs
        t_eval = np.arange(1, periods + 1) * (2 * math.pi / float(om))
        rate, _, n = evals_per_second(pack(sc).p, np.array(sc.initial_state(), dtype=float),
                                      t_eval, sc.simulation.rtol, sc.simulation.atol, 1e-3)
        n_limit += n
        cpu_limit += n / rate
    out = {"kernel_evals_per_s": n_kernel / cpu_kernel, "limit_evals_per_s": n_limit / cpu_limit}
    out["kernel_over_limit"] = out["kernel_evals_per_s"] / out["limit_evals_per_s"]
    print(f"RHS evaluations per CPU second, {len(omegas)} omegas x {periods} periods: kernel "
          f"{out['kernel_evals_per_s'] / 1e6:.2f} M/s, limit loop "
          f"{out['limit_evals_per_s'] / 1e6:.2f} M/s ({100 * out['kernel_over_limit']:.0f} % "
          "of the limit)", flush=True)
    return out


def projected(values, n: int, workers: int) -> dict:
    """Thread CPU s of one fresh diagram point at ``n`` omegas spread over ``values`` without
    exponents, with lambda1 and with all 8, projected to every omega on ``workers`` cores."""

    picks = values[np.linspace(0, values.size - 1, n).round().astype(int)]
    orbit_point({"excitation.omega": float(picks[0])}, None,
                OrbitContext(load_scenario(SCENARIO, {"sweep.periods": 20,
                                                      "sweep.record_from": 10}),
                             lyapunov=8, lyapunov_checks=()))  # load the caches
    out = {}
    for label, k in (("diagram", 0), ("lambda1", 1), ("spectrum", 8)):
        ctx = OrbitContext(load_scenario(SCENARIO), lyapunov=k, lyapunov_checks=())
        cpu = 0.0
        for om in picks:
            t0 = time.thread_time()
            orbit_point({"excitation.omega": float(om)}, None, ctx)
            cpu += time.thread_time() - t0
        per_point = cpu / n
        out[label] = {"cpu_per_point_s": per_point,
                      "projected_s": per_point * values.size / workers}
        print(f"projected one pass, {label}: {per_point:.2f} s CPU per omega ({n} omegas) -> "
              f"{per_point * values.size / workers:.0f} s for {values.size} omegas on "
              f"{workers} cores", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 omegas instead of 250")
    ap.add_argument("--no-lyapunov", action="store_true")
    ap.add_argument("--no-diagram", action="store_true")
    ap.add_argument("--no-scipy", action="store_true", help="skip the solve_ivp comparison")
    ap.add_argument("--cpu", type=int, default=0, metavar="N",
                    help="CPU time of the stroboscopic map at N omegas, in this process")
    ap.add_argument("--up-down", action="store_true", help="also time the up and down pass")
    ap.add_argument("--spectrum", action="store_true",
                    help="also time the diagram with the full 8-exponent spectrum")
    ap.add_argument("--project", type=int, default=0, metavar="N",
                    help="CPU time per point at N omegas, projected to the whole diagram")
    ap.add_argument("--limit-omegas", type=int, default=4, metavar="N",
                    help="omegas of the kernel vs limit-loop comparison (0: skip)")
    ap.add_argument("--scipy-periods", type=int, default=8000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    summary: dict = {"machine_cpus": os.cpu_count(), "load_avg_start": os.getloadavg()}
    err = check_python_rhs(load_scenario(SCENARIO))
    print(f"plain-Python RHS vs kernel rhs: max rel. difference {err:.1e}", flush=True)
    assert err < 1e-10, err
    summary["python_rhs_error"] = err
    sc = load_scenario(SCENARIO)
    values = np.linspace(sc.sweep.values.start, sc.sweep.values.stop, sc.sweep.values.num)
    if args.quick:
        values = values[::12][:20]
    if not args.no_diagram:
        wall, ds = timed_sweep(list(values), 0, args.workers)
        n_gap = int(np.sum(ds["gap"].values))
        print(f"diagram: {values.size} omegas x {sc.sweep.periods} periods: {wall:.1f} s "
              f"({n_gap} gaps)", flush=True)
        summary["diagram_s"] = wall
        summary["diagram_gaps"] = n_gap
    if args.limit_omegas:
        picks = values[np.linspace(0, values.size - 1, args.limit_omegas).round().astype(int)]
        summary["limit"] = kernel_vs_limit(picks, sc.sweep.periods)
    if args.up_down and not args.no_diagram:
        wall, _ = timed_sweep(list(values), 0, args.workers, both_directions=True)
        print(f"diagram up and down: {2 * values.size} points: {wall:.1f} s", flush=True)
        summary["diagram_up_down_s"] = wall
    if args.project:
        summary["projected"] = projected(values, args.project, args.workers)
    if args.cpu:
        stroboscopic_map(load_scenario(SCENARIO), periods=2, record_from=0)  # load the caches
        cpu = 0.0
        for om in values[:: max(1, values.size // args.cpu)][: args.cpu]:
            one = load_scenario(SCENARIO, {"excitation.omega": float(om)})
            t0 = time.thread_time()
            stroboscopic_map(one)
            cpu += time.thread_time() - t0
        print(f"stroboscopic map, {args.cpu} omegas x {sc.sweep.periods} periods: {cpu:.2f} s "
              "CPU", flush=True)
        summary["strobo_cpu_s"] = cpu
    if not args.no_lyapunov:
        wall, ds = timed_sweep(list(values), 1, args.workers)
        lam = ds["lyapunov"].values[:, 0]
        print(f"diagram + lambda1: {wall:.1f} s; lambda1 > 0 at {np.sum(lam > 0)} of "
              f"{np.sum(np.isfinite(lam))} omegas", flush=True)
        summary["diagram_lyapunov_s"] = wall
        om = ds["excitation_omega"].values
        for name, target in (("omega_62", 8.168), ("omega_230", 8.908)):
            i = int(np.argmin(np.abs(om - target)))
            summary[name] = {"omega": float(om[i]), "lambda1": float(lam[i]),
                             "error": float(ds["lyapunov_error"].values[i, 0])}
    if args.spectrum:
        wall, ds = timed_sweep(list(values), 8, args.workers)
        ky = ds["kaplan_yorke"].values if "kaplan_yorke" in ds else np.full(1, np.nan)
        print(f"diagram + full spectrum: {wall:.1f} s; Kaplan-Yorke dimension "
              f"{np.nanmin(ky):.3f} .. {np.nanmax(ky):.3f}", flush=True)
        summary["diagram_spectrum_s"] = wall
    if not args.no_scipy:
        rows = scipy_vs_compiled([8.168, 8.908], args.scipy_periods)
        summary["scipy"] = rows
        summary["scipy_ratio_min"] = min(r["ratio"] for r in rows)
        summary["scipy_cpu_ratio_min"] = min(r["cpu_ratio"] for r in rows)
    summary["load_avg_end"] = os.getloadavg()
    print(json.dumps(summary, indent=1))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(summary, fh, indent=1)


if __name__ == "__main__":
    main()
