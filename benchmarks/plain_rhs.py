"""The reference right-hand side as plain Python (no numba): the baseline benchmarks compare
against. It calls the pure-Python originals (``.py_func``) of the generated equations, so it is
the same model, and :func:`check` verifies it against ``pendulab.models.rhs``."""

from __future__ import annotations

import math

import numpy as np

from pendulab.models.generated import equations as eq


def make_plain_rhs(scenario):
    """f(t, y) for connection "spring", sine excitation, tanh Coulomb + viscous friction,
    coils off, taut cable: the Fig. 8/9 settings."""
    r, f, e = scenario.rig, scenario.friction, scenario.excitation
    if r.connection != "spring" or scenario.coils.enabled or e.kind != "sine":
        raise ValueError("the plain baseline covers the Fig. 8/9 settings only")
    eom = eq.eom_spring.py_func
    prm = (r.M, r.m1, r.m2, r.l20, r.k, r.c, r.g, r.s, r.Ln, f.d[0], f.d[1],
           1.0 if f.normal_tension == "dynamic" else 0.0,
           1.0 if f.cable_speed == "per_pulley" else 0.0)
    cs = prm[-1]
    mu1, mu2 = f.mu if f.model != "none" else (0.0, 0.0)
    eps, f0, w, th = f.eps, e.f0, e.omega, e.theta

    def rhs(t, y):
        ph = w * t + th
        X0d = f0 * w * math.cos(ph)
        X0dd = -f0 * w * w * math.sin(ph)
        f1 = mu1 * math.tanh((cs * X0d + y[4]) / eps)
        f2 = mu2 * math.tanh(y[4] / eps)
        A, b = eom(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], X0d, X0dd, 0.0, f1, f2,
                   *prm)
        qdd = np.linalg.solve(A, b)
        return np.concatenate((y[4:8], qdd))

    return rhs


def check(scenario, n: int = 20, seed: int = 0) -> float:
    """Largest relative difference to ``pendulab.models.rhs`` at random states."""
    import pendulab

    rhs = make_plain_rhs(scenario)
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(n):
        y = np.array(scenario.initial_state()) + rng.normal(0, 0.1, 8)
        t = rng.uniform(0, 10)
        a, b = rhs(t, y), pendulab.models.rhs(scenario, t, y)
        worst = max(worst, float(np.max(np.abs(a - b) / (1 + np.abs(b)))))
    return worst
