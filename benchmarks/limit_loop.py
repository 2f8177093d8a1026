"""The limit: a minimal compiled Dormand-Prince loop over the rig's generated equations.

What a stroboscopic sweep point would cost with nothing but the arithmetic of the equations
and of the method: the sine slider, tanh friction, the scalar generated equations of the
spring link (``eom_spring_scalars``) and the scalar pivoted LU (``linalg.lu_solve4``), all
inlined into one fixed-size (8) DOPRI5 loop with scipy's step control, landing on every sample
time, no events, no dense output, no mode or parameter-class branches. The same equations and
the same step control as the kernel, so it takes the same steps (``benchmarks/sweep_speed.py``
checks the samples agree) and its evaluations per second are the ceiling of the kernel's.

    .venv/bin/python benchmarks/limit_loop.py [--omega 8.168] [--periods 2000]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from numba import njit

from pendulab.integrator import tableaus as tab
from pendulab.models import parameters as P
from pendulab.models.generated.equations import eom_spring_scalars
from pendulab.models.linalg import lu_solve4

_A = tab.DOPRI5_A
_B = tab.DOPRI5_B
_C = tab.DOPRI5_C
_E = tab.DOPRI5_E


# without numba's reference counting, as the kernel's analysis right-hand side
@njit(cache=True, error_model="numpy", _nrt=False)
def limit_rhs(t, y, p, out):
    """dy/dt of the taut spring-linked rig, sine slider, tanh friction, coils off."""
    f0, w, th = p[P.EXC_PRM], p[P.EXC_PRM + 1], p[P.EXC_PRM + 2]
    ph = w * t + th
    sn = math.sin(ph)
    X0d = f0 * w * math.cos(ph)
    X0dd = -f0 * w * w * sn
    eps = p[P.EPS]
    f1 = p[P.MU1] * math.tanh((p[P.CS] * X0d + y[4]) / eps)
    f2 = p[P.MU2] * math.tanh(y[4] / eps)
    (a00, a01, _, a03, a11, a12, _, a22, a23, a33,
     b0, b1, b2, b3) = eom_spring_scalars(
        y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0d, X0dd, 0.0, f1, f2, p[P.M],
        p[P.M1], p[P.M2], p[P.L20], p[P.K], p[P.C], p[P.G], p[P.S], p[P.LN], p[P.D1],
        p[P.D2], p[P.ND], p[P.CS])
    x0, x1, x2, x3 = lu_solve4(a00, a01, 0.0, a03, a01, a11, a12, 0.0, 0.0, a12, a22, a23,
                               a03, 0.0, a23, a33, b0, b1, b2, b3)
    for i in range(4):
        out[i] = y[4 + i]
    out[4], out[5], out[6], out[7] = x0, x1, x2, x3


@njit(cache=True, error_model="numpy")
def limit_strobe(p, y0, t_eval, rtol, atol, h0):
    """Samples y(t_eval) (n, 8) from (0, y0) and the RHS evaluations; first step h0 (s)."""
    n = 8
    K = np.empty((7, n))
    y = y0.copy()
    ys = np.empty(n)
    y_new = np.empty(n)
    out = np.empty((t_eval.size, n))
    t = 0.0
    limit_rhs(t, y, p, K[0])
    n_rhs = 1
    h_abs = h0
    for i_out in range(t_eval.size):
        target = t_eval[i_out]
        while t < target:
            rejected = False
            while True:
                h_prop = h_abs
                t_new = t + h_abs
                clipped = t_new > target
                if clipped:
                    t_new = target
                h = t_new - t
                h_abs = abs(h)
                for s in range(1, 6):
                    for j in range(n):
                        acc = 0.0
                        for m in range(s):
                            if _A[s, m] != 0.0:
                                acc += _A[s, m] * K[m, j]
                        ys[j] = y[j] + acc * h
                    limit_rhs(t + _C[s] * h, ys, p, K[s])
                for j in range(n):
                    acc = 0.0
                    for m in range(6):
                        if _B[m] != 0.0:
                            acc += K[m, j] * _B[m]
                    y_new[j] = y[j] + h * acc
                limit_rhs(t_new, y_new, p, K[6])
                n_rhs += 6
                s2 = 0.0
                for j in range(n):
                    sc = atol + max(abs(y[j]), abs(y_new[j])) * rtol
                    e = 0.0
                    for m in range(7):
                        if _E[m] != 0.0:
                            e += K[m, j] * _E[m]
                    e = e * h / sc
                    s2 += e * e
                err = np.sqrt(s2) / n**0.5
                if err < 1.0:
                    fac = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** -0.2)
                    if rejected:
                        fac = min(1.0, fac)
                    h_abs *= fac
                    if clipped and not rejected:
                        h_abs = max(h_abs, h_prop)
                    break
                h_abs *= max(0.2, 0.9 * err ** -0.2)
                rejected = True
            t = t_new
            y[:] = y_new
            K[0] = K[6]
        out[i_out] = y
    return out, n_rhs


def evals_per_second(p: np.ndarray, y0: np.ndarray, t_eval: np.ndarray, rtol: float,
                     atol: float, h0: float) -> tuple[float, np.ndarray, int]:
    """(RHS evaluations per CPU second of this thread, samples, evaluations) of one run."""
    limit_strobe(p, y0, t_eval[:2], rtol, atol, h0)  # compile or load
    start = time.thread_time()
    ys, n_rhs = limit_strobe(p, y0, t_eval, rtol, atol, h0)
    return n_rhs / (time.thread_time() - start), ys, n_rhs


def main() -> int:
    from pendulab import load_scenario
    from pendulab.models.parameters import pack

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--omega", type=float, default=8.168)
    ap.add_argument("--periods", type=int, default=2000)
    args = ap.parse_args()
    sc = load_scenario("fig09_bifurcation", {"excitation.omega": args.omega})
    T = 2 * math.pi / args.omega
    rate, _, n = evals_per_second(pack(sc).p, np.array(sc.initial_state(), float),
                                  np.arange(1, args.periods + 1) * T, sc.simulation.rtol,
                                  sc.simulation.atol, 1e-3)
    print(f"limit loop: {n} RHS evaluations, {rate / 1e6:.2f} M/s (thread CPU time)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
