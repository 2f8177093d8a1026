"""Orbit diagrams of the rig: the point function for :mod:`.sweep` and the sweep set-up.

One point = one value of a scenario key (``excitation.omega`` or any other, and a second key
for two-parameter maps): ``sweep.periods`` forcing periods of the scenario's system on the
context's backend (:func:`.system.system_for`, the same code for every backend), the
stroboscopic samples of periods ``record_from + 1 ... periods`` (l1 and the full state), the
status (a gap where an l1 bound ended the run), the detected period and optionally the leading
Lyapunov exponents with their error and convergence check.

Continuation (``continuation=True``): each value starts at t = 0 from the previous value's
final state (the phase reset: the previous run ends after a whole number of periods, so the
excitation phase omega t + theta restarts where it was). A point that ended at a bound hands on
the state it started from instead (its own final state lies on the bound), so a gap does not
break the chain. Fresh starts: every value from the scenario's initial state. Both directions
run as two chains, which keeps the two cores of the dev machine busy; ``n_chunks`` splits each
direction further (each chunk begins fresh, see ``sweep.split_chain``).

Exponent convention: :data:`.conventions.EXPONENT_CONVENTION` (8-D state, no phase variable;
on an engine the same exponents from finite-difference tangents of the period map, see
:class:`.system.EngineSystem`).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .periods import detect_period
from .sweep import (
    Point,
    PointResult,
    continuation_chains,
    fresh_chains,
    make_chains,
    split_chain,
)

if TYPE_CHECKING:
    from pendulab.scenario import Scenario

__all__ = ["OrbitContext", "orbit_point", "orbit_chains", "parse_values", "period_features",
           "periods_across_chains", "BASIS_TRANSIENT"]

BASIS_TRANSIENT = 50.0
"""Longest tangent-basis transient (s) of a sweep point. Its orbit starts on the attractor
(after the stroboscopic run); a tangent vector not yet aligned with the leading direction still
grows at lambda_1, and the alignment only biases the average by about
log(projection) / window ~ 1e-3 1/s over the 1540 s window, below the block-spread error."""


@dataclass(frozen=True)
class OrbitContext:
    """Everything a worker needs, picklable: the scenario itself travels (a worker never reads
    the user's file), with the point's parameters applied on top of it.

    ``lyapunov``: number of leading exponents per point (0: none); ``lyapunov_checks``: the
    convergence reruns of :meth:`.system.RigSystem.spectrum` (those of the backend's
    ``convergence_checks``). ``backend``: any registered backend, run through
    :func:`.system.system_for` ("reference": the compiled integrator with exact tangents; an
    engine: ``pendulab.simulate`` on the stroboscopic times, finite-difference tangents).
    """

    scenario: Scenario
    lyapunov: int = 0
    lyapunov_checks: tuple[str, ...] = ("tolerance",)
    backend: str = "reference"
    max_period: int = 32

    @property
    def content_hash(self) -> str:
        """Identity of the sweep's context for its manifest: the scenario's content hash (not
        its path) and the settings; a resume with anything else refuses."""
        return "sha256:" + self.scenario.hash + ":" + json.dumps(
            [self.lyapunov, list(self.lyapunov_checks), self.backend, self.max_period])


def _scenario_for(ctx: OrbitContext, params: dict[str, Any]) -> Scenario:
    return ctx.scenario.replace(**params) if params else ctx.scenario


def period_features(y: np.ndarray) -> np.ndarray:
    """Bounded, continuous coordinates of 8-D samples for period detection:
    [l1, l2, sin phi1, cos phi1, sin phi2, cos phi2] (m and dimensionless).

    The angles must be wrapped: a pendulum that swings over the top (m1 circled a point pulley
    15-175 times in Fig. 9 below omega = 8.0 before the l1 bound was physical) has unbounded
    angles, which would both split one phase's points apart and inflate the RMS size that
    the recurrence threshold scales with."""
    return np.column_stack([y[:, 0], y[:, 1], np.sin(y[:, 2]), np.cos(y[:, 2]),
                            np.sin(y[:, 3]), np.cos(y[:, 3])])


def _period_of(y: np.ndarray, max_period: int, rtol: float | None = None,
               atol: float | None = None) -> int:
    """Detected period (0: none, -1: too few samples) of the recorded samples, see
    :func:`period_features`; ``rtol`` / ``atol``: the run's integration tolerances, which set
    the threshold's noise floor (:func:`.periods.recurrence_threshold`)."""
    if y.shape[0] < 4:
        return -1
    return detect_period(period_features(y), max_period=max_period, rtol=rtol, atol=atol)


def periods_across_chains(values: Sequence[float], periods: Sequence[int]) -> dict[float, int]:
    """The period of each parameter value that every chain through it detected (both
    continuation directions, fresh starts ...), 0 where the chains disagree: a label that
    depends on the chain is not a property of the attractor at that value. ``values[i]`` and
    ``periods[i]``: one sweep point each."""
    found: dict[float, set[int]] = {}
    for v, p in zip(values, periods, strict=True):
        found.setdefault(float(v), set()).add(int(p))
    return {v: (ps.pop() if len(ps) == 1 else 0) for v, ps in found.items()}


#: long_name and units of what :func:`orbit_point` stores, as :func:`.sweep.collect` gathers it
POINT_VARIABLES: dict[str, tuple[str, str]] = {
    "l1": ("l1 at the stroboscopic samples t0 + n T (recorded periods)", "m"),
    "l1_count": ("number of recorded stroboscopic samples", "1"),
    "state": ("state [l1, l2, phi1, phi2, rates] at the stroboscopic samples",
              "m, m, rad, rad, m/s, m/s, rad/s, rad/s"),
    "status": ("why the point's run stopped", "1"),
    "gap": ("the run ended at an l1 bound before the recorded periods (1: gap)", "1"),
    "periods_done": ("forcing periods run", "1"),
    "t_final": ("time the run ended at", "s"),
    "start": ("fresh start or continued from the previous point", "1"),
    "period": ("detected period in forcing periods (0: none found, -1: gap)", "1"),
    "n_rhs": ("right-hand-side evaluations", "1"),
    "wall_s_orbit": ("wall time of the stroboscopic run", "s"),
    "wall_s": ("wall time of the point", "s"),
    "wall_s_lyapunov": ("wall time of the Lyapunov exponents", "s"),
    "lyapunov": ("Lyapunov exponents, largest first", "1/s"),
    "lyapunov_error": ("error estimate of each exponent", "1/s"),
    "lyapunov_delta": ("change of each exponent under the convergence rerun", "1/s"),
    "lyapunov_flagged": ("exponent moved by more than its error under the rerun (1: "
                         "flagged)", "1"),
    "lyapunov_status": ("why the exponents' run stopped", "1"),
    "lyapunov_converged": ("every exponent within its error under the rerun (1: yes)", "1"),
    "kaplan_yorke": ("Kaplan-Yorke dimension from the exponents", "1"),
    "lyapunov_sum": ("sum of the exponents", "1/s"),
    "trace_average": ("time average of the trace of the Jacobian", "1/s"),
}


def _tolerances(sc: Scenario, ctx: OrbitContext) -> tuple[float | None, float | None]:
    """(rtol, atol) of the reference integrator; an engine's error is its step's (None)."""
    if ctx.backend != "reference":
        return None, None
    return sc.simulation.rtol, sc.simulation.atol


def orbit_point(params: dict[str, Any], initial_state: np.ndarray | None,
                ctx: OrbitContext) -> PointResult:
    """One point of an orbit diagram (see the module docstring); a pure function.

    Written against :class:`.system.RigSystem`: the same code for every backend."""
    from .system import system_for

    start = time.perf_counter()
    sc = _scenario_for(ctx, params)
    periods, record_from = sc.sweep.periods, sc.sweep.record_from
    n_rec = periods - record_from
    y0 = None if initial_state is None else np.asarray(initial_state, float)
    system = system_for(sc, ctx.backend, y0)
    res = system.orbit(periods, record_from)
    state = np.full((n_rec, 8), np.nan)
    state[: res.y.shape[0]] = res.y
    completed = res.status == "completed"
    attrs: dict[str, Any] = {
        "status": res.status,
        "gap": not completed,
        "periods_done": int(res.periods_done),
        "t_final": float(res.t_final),
        "start": "fresh" if initial_state is None else "continued",
        "period": _period_of(res.y, ctx.max_period, *_tolerances(sc, ctx)) if completed else -1,
        "n_rhs": int(res.n_rhs),
        "wall_s_orbit": time.perf_counter() - start,
    }
    data: dict[str, np.ndarray] = {"l1": state[:, 0].copy(), "state": state}
    dims = {"l1": ("sample",), "state": ("sample", "state_var")}
    if ctx.lyapunov > 0:
        data.update(_exponents(system, ctx, res, attrs))
        dims.update({k: ("exponent",) for k in ("lyapunov", "lyapunov_error",
                                                 "lyapunov_delta", "lyapunov_flagged")})
    attrs["wall_s"] = time.perf_counter() - start
    # A gap hands on the state it started from: its own final state lies on the l1 bound.
    final = res.y_final if completed else (None if y0 is None else y0[:8].copy())
    return PointResult(data=data, attrs=attrs, final_state=final, dims=dims)


def _exponents(system, ctx: OrbitContext, res, attrs: dict[str, Any]) -> dict[str, np.ndarray]:
    """Leading exponents over the recorded window, from the end of the stroboscopic run."""
    k = ctx.lyapunov
    nan = np.full(k, np.nan)
    out = {"lyapunov": nan.copy(), "lyapunov_error": nan.copy(), "lyapunov_delta": nan.copy(),
           "lyapunov_flagged": np.ones(k, dtype=bool)}
    attrs.update({"lyapunov_status": "skipped (gap)", "lyapunov_converged": False,
                  "kaplan_yorke": math.nan, "lyapunov_sum": math.nan, "trace_average": math.nan})
    if res.status != "completed":
        return out
    sc = system.scenario
    # Averaging window = the recorded periods (the paper's window); the orbit is already on
    # its attractor, so the transient only has to align the tangent basis. The run ended
    # after whole periods: restarting the clock at t = 0 keeps the forcing phase.
    window = (sc.sweep.periods - sc.sweep.record_from) * res.period
    system.reinit(res.y_final, t=0.0)
    chk = system.spectrum(checks=ctx.lyapunov_checks, t_total=window, n_exponents=k,
                          transient=min(sc.lyapunov.transient, BASIS_TRANSIENT))
    b = chk.base
    attrs["lyapunov_status"] = b.status
    if b.spectrum is not None:
        out["lyapunov"] = b.exponents.copy()
        out["lyapunov_error"] = b.error.copy()
        out["lyapunov_delta"] = chk.delta.copy()
        out["lyapunov_flagged"] = chk.flagged.copy()
        attrs["lyapunov_converged"] = chk.converged
        attrs["lyapunov_sum"] = float(b.spectrum.sum)
        attrs["trace_average"] = b.trace_average
        attrs["kaplan_yorke"] = chk.kaplan_yorke
    attrs["wall_s_lyapunov"] = b.wall_s + sum(c.wall_s for c in chk.checks.values())
    return out


def parse_values(text: str) -> list[float]:
    """``"start:stop:num"`` (inclusive linspace, as numpy) or a comma list ``"7.9,8.0"``."""
    text = text.strip()
    try:
        if ":" in text:
            a, b, n = text.split(":")
            return [float(v) for v in np.linspace(float(a), float(b), int(n))]
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError as exc:
        raise ValueError(f"--values {text!r}: expected start:stop:num or a comma list") from exc


def orbit_chains(
    param: str,
    values: Sequence[float],
    *,
    continuation: bool = True,
    both_directions: bool = True,
    n_chunks: int = 1,
    param2: str | None = None,
    values2: Sequence[float] | None = None,
) -> list[list[Point]]:
    """Chains of an orbit diagram (1-D) or of a two-parameter map (one chain per ``param2``
    value, continuing along ``param``; fresh starts when ``continuation`` is False)."""
    if param2:
        if not values2:
            raise ValueError(f"--param2 {param2!r} needs --values2")
        if continuation:
            groups = [[{param2: v2, param: v} for v in chunk] for v2 in values2
                      for chunk in split_chain(values, n_chunks)]
            return make_chains(groups)
        return make_chains([[{param2: v2, param: v}] for v2 in values2 for v in values])
    if continuation:
        return continuation_chains(param, values, both_directions=both_directions,
                                   n_chunks=n_chunks)
    return fresh_chains(param, values)
