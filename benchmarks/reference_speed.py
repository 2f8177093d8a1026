"""Reference integrator speed: the Fig. 9 case at omega = 8.168 for 8000 forcing periods at
rtol = atol = 1.5e-6, three ways in one run:

1. scipy solve_ivp RK45 with a plain Python right-hand side (the baseline),
2. solve_ivp LSODA with the numba right-hand side,
3. the compiled Dormand-Prince 5(4) integrator (numba, end to end).

Prints wall times, RHS evaluations per second and the ratios (targets: 3. >= 50x 1. and
>= 15x 2.), and checks that the three final states agree within tolerance (omega = 8.168 lies
on a stable period-1 orbit, so all three converge to the same attractor).

    python benchmarks/reference_speed.py [--periods 8000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from plain_rhs import check, make_plain_rhs
from scipy.integrate import solve_ivp

import pendulab
from pendulab.integrator.rig import integrate_rig
from pendulab.models import kernel as K
from pendulab.models.parameters import pack


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--periods", type=int, default=8000)
    ap.add_argument("--omega", type=float, default=8.168)
    args = ap.parse_args()
    sc = pendulab.load_scenario("fig09_bifurcation", overrides={"excitation.omega": args.omega})
    T = 2 * np.pi / sc.excitation.omega
    t_end = args.periods * T
    y0 = np.array(sc.initial_state())
    tol = sc.simulation.rtol
    print(f"Fig. 9 at omega = {args.omega}: {args.periods} periods = {t_end:.1f} s, "
          f"rtol = atol = {tol:g}")
    print(f"plain-Python RHS vs pendulab.models.rhs: max rel. difference {check(sc):.1e}")

    rows = []
    # 3. compiled (warm up the caches first: compile time is reported separately)
    t0 = time.perf_counter()
    integrate_rig(sc, np.array([0.0, T]), y0)
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    raw = integrate_rig(sc, np.array([0.0, t_end]), y0)
    wall = time.perf_counter() - t0
    rows.append(("compiled DOPRI5 (numba)", wall, raw.n_rhs, raw.y_final[:8]))

    # 2. LSODA with the compiled right-hand side
    pk = pack(sc)
    d = np.empty(8)

    def f_numba(t, y):
        K.rhs(t, y, pk.p, 0, d)
        return d.copy()

    t0 = time.perf_counter()
    sol = solve_ivp(f_numba, (0.0, t_end), y0, method="LSODA", rtol=tol, atol=tol)
    rows.append(("solve_ivp LSODA, numba RHS", time.perf_counter() - t0, sol.nfev,
                 sol.y[:, -1]))

    # 1. RK45 with a plain Python right-hand side
    f_plain = make_plain_rhs(sc)
    t0 = time.perf_counter()
    sol = solve_ivp(f_plain, (0.0, t_end), y0, method="RK45", rtol=tol, atol=tol)
    rows.append(("solve_ivp RK45, plain Python RHS", time.perf_counter() - t0, sol.nfev,
                 sol.y[:, -1]))

    print(f"\n(compile/cache load of the compiled path: {compile_s:.2f} s, not counted)")
    print(f"{'method':36s} {'wall [s]':>9s} {'RHS evals':>11s} {'evals/s':>11s}")
    for name, w, n, _ in rows:
        print(f"{name:36s} {w:9.2f} {n:11d} {n / w:11.3g}")
    base, lsoda = rows[2][1], rows[1][1]
    fast = rows[0][1]
    print(f"\nspeed-up of the compiled integrator: {base / fast:.0f}x over RK45 + Python RHS "
          f"(target >= 50x), {lsoda / fast:.0f}x over LSODA + numba RHS (target >= 15x)")
    yc = rows[0][3]
    for name, _, _, yf in rows[1:]:
        dl = np.abs(yf - yc)
        print(f"final state vs compiled, {name}: max |dy| = {dl.max():.2e} "
              f"(l1: {dl[0]:.2e} m)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
