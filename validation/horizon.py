"""The comparison horizon of a scenario: how long an engine can be expected to track the truth.

A smooth, regular run can be compared over its whole span. In a chaotic setting every
integration error grows like ``exp(lambda1 t)``, so after a few Lyapunov times ``1/lambda1`` any
two correct integrators disagree by the size of the attractor and a pointwise comparison only
measures chaos. The horizon is therefore:

1. ``simulation.horizon`` (s) when the scenario declares one (> 0);
2. otherwise ``n_lyapunov / lambda1`` when the finite-time largest Lyapunov exponent, estimated
   from the reference itself, says the run is longer than ``n_lyapunov`` Lyapunov times;
3. otherwise the whole run.

``lambda1`` comes from two reference runs started ``delta0`` apart (a twin-run divergence
estimate, cheap: two reference runs; the QR spectrum of :mod:`pendulab.analysis.lyapunov` is
the accurate tool for the asymptotic exponent). The separation is measured in the world
positions of m1 and m2 (m) and the slope of ``log(separation)`` is fitted by least squares
over the part of the run where the separation has grown by at least ``10x`` and is still below
``saturation`` (past it the separation is bounded by the attractor's size, not exponential).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Horizon", "twin_run_lyapunov", "comparison_horizon"]

# Lyapunov times a chaotic comparison spans: an engine error of 1e-6 m grows to ~1.5e-4 m in 5.
N_LYAPUNOV = 5.0


@dataclass(frozen=True)
class Horizon:
    """The span compared: ``t_end`` (s, absolute time), ``lambda1`` (1/s, NaN if not
    estimated) and ``source`` ("declared" | "lyapunov" | "whole run")."""

    t_end: float
    lambda1: float
    source: str

    @property
    def describe(self) -> str:
        lam = "" if not np.isfinite(self.lambda1) else f", lambda1 = {self.lambda1:.3g} 1/s"
        return f"{self.t_end:.4g} s ({self.source}{lam})"


def _separation(a, b) -> np.ndarray:
    n = min(a.sizes["time"], b.sizes["time"])
    d2 = np.zeros(n)
    for k in ("x1", "y1", "x2", "y2"):
        d2 += (a[k].values[:n] - b[k].values[:n]) ** 2
    return np.sqrt(d2)


def twin_run_lyapunov(scenario, ref=None, *, delta0: float = 1e-8,
                      saturation: float = 1e-2) -> float:
    """Finite-time largest Lyapunov exponent (1/s) of the reference over the scenario's run.

    ``ref`` is the reference trajectory if already computed. The twin starts with phi1 and
    phi2 shifted by ``delta0`` (rad). Returns NaN when the run ends too early to fit.
    """
    import pendulab

    if ref is None:
        ref = pendulab.simulate(scenario, backend="reference")
    y0 = np.asarray(scenario.initial_state(), dtype=float)
    y0[2] += delta0
    if scenario.rig.connection != "none":
        y0[3] += delta0
    twin = pendulab.simulate(scenario, backend="reference", initial_state=y0)
    d = _separation(ref, twin)
    t = ref.time.values[: d.size]
    ok = np.isfinite(d) & (d > 0)
    if ok.sum() < 4:
        return float("nan")
    d, t = d[ok], t[ok]
    d_start = d[0]
    # Fit only the exponential phase: past the initial alignment of the perturbation with the
    # unstable direction (10x growth) and before saturation.
    sel = (d >= 10 * d_start) & (d <= saturation)
    if sel.sum() < 4:
        # No growth beyond 10x over the run: the fitted slope over the whole run bounds lambda1.
        sel = d <= saturation
    if sel.sum() < 4:
        return float("nan")
    slope = np.polyfit(t[sel], np.log(d[sel]), 1)[0]
    return float(slope)


def comparison_horizon(scenario, ref=None, *, n_lyapunov: float = N_LYAPUNOV) -> Horizon:
    """The horizon (see the module docstring) of ``scenario``; ``ref``: its reference run."""
    sim = scenario.simulation
    duration = sim.t_end - sim.t_start
    if sim.horizon > 0:
        return Horizon(sim.t_start + min(sim.horizon, duration), float("nan"), "declared")
    lam = twin_run_lyapunov(scenario, ref)
    if np.isfinite(lam) and lam > 0 and n_lyapunov / lam < duration:
        return Horizon(sim.t_start + n_lyapunov / lam, lam, "lyapunov")
    return Horizon(sim.t_end, lam, "whole run")
