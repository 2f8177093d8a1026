"""Stroboscopic map and Poincare sections of the rig on the compiled integrator.

Conventions (docs/physics.md, "Dynamics analysis conventions"):

* stroboscopic samples at ``t = t0 + n T``, ``T = 2 pi / omega`` (s), integrating TO each sample
  time: the compiled Dormand-Prince kernel with ``land_on_eval=True`` clips every step that
  would pass a sample time so that it ends exactly on it (the step-size controller is not reset
  by the clipping, so sampling costs almost nothing);
* Poincare sections on any hyperplane ``n . y = c`` of the 8-D state, located as integrator
  events (Brent on the dense output) and crossed in a chosen sense;
* a run that meets an l1 bound ends there with the status "l1_lower_bound" / "l1_upper_bound":
  the orbit diagram shows a gap.

Scenarios covered by :mod:`.rig_system` (smooth friction, bilateral cable) run on its
allocation-light equations; the others on the reference kernel itself (slack cable, LuGre).
The exact stick-slip model needs the reference backend's own event loop and is not offered here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pendulab.backends.reference import integrator as I
from pendulab.backends.reference.backend import _status_name
from pendulab.models import kernel as K
from pendulab.models.parameters import pack

from pendulab.backend import initial_vector
from pendulab.errors import ScenarioError

from . import rig_system as R
from .poincare import Hyperplane

__all__ = [
    "StroboscopicResult",
    "SectionResult",
    "forcing_period",
    "stroboscopic_map",
    "poincare_section",
    "rig_equations",
]


def forcing_period(scenario) -> float:
    """Forcing period T = 2 pi / omega (s) of the scenario's excitation."""
    omega = float(scenario.excitation.omega)
    if omega <= 0.0:
        raise ScenarioError(f"scenario key 'excitation.omega' = {omega}: needs omega > 0 for a "
                         "stroboscopic map")
    return 2.0 * math.pi / omega


def rig_equations(scenario, section: Hyperplane | None = None) -> tuple[Any, Any, Any, np.ndarray,
                                                                    np.ndarray, int]:
    """(rhs, events, jump, p, directions, n_state) of the scenario for the compiled kernel."""
    if scenario.friction.model == "stick_slip":
        raise ScenarioError("scenario key 'friction.model' = 'stick_slip': the exact stick-slip "
                         "model runs only through the reference backend; use "
                         "'coulomb_viscous' (tanh) for the analyses")
    packed = pack(scenario, section)
    directions = K.DIRECTIONS.copy()
    if section is not None:
        # The kernel's direction table is fixed (0 for the section); the sense is ours to set.
        directions[K.EV_SECTION] = int(section.direction)
    if R.supports(scenario):
        return R.rhs, R.events, R.jump, packed.p, directions, packed.n_state
    return K.rhs, K.events, K.jump, packed.p, directions, packed.n_state


def _tolerances(scenario, rtol, atol, method):
    sim = scenario.simulation
    method = method or sim.integrator
    if method not in I.METHODS:
        raise ScenarioError(f"scenario key 'simulation.integrator' = {method!r}: the analyses run "
                         f"on the compiled kernel ({', '.join(sorted(I.METHODS))})")
    return (float(sim.rtol if rtol is None else rtol), float(sim.atol if atol is None else atol),
            I.METHODS[method])


def _start_state(scenario, y0, n_state):
    y = np.zeros(n_state)
    if y0 is None:
        y[:8] = initial_vector(scenario, None)
    else:
        y0 = np.asarray(y0, dtype=float).ravel()
        y[: min(y0.size, n_state)] = y0[:n_state]
    return y


@dataclass(frozen=True)
class StroboscopicResult:
    """Stroboscopic samples ``y(t0 + n T)`` for ``n = record_from + 1 ... periods``.

    Attributes:
        n: period numbers of the samples reached, shape (m,).
        t: sample times, s, shape (m,).
        y: states at ``t`` (8-D, SI units), shape (m, 8); m < periods - record_from when a bound
            ended the run.
        status: "completed", "l1_lower_bound", "l1_upper_bound", "diverged" or "failed: ...".
        t_final: time where the integration stopped, s.
        y_final: state there, shape (8,).
        periods_done: whole forcing periods completed.
        period: forcing period T, s.
        n_rhs, n_accepted, n_rejected: integrator work.
    """

    n: np.ndarray
    t: np.ndarray
    y: np.ndarray
    status: str
    t_final: float
    y_final: np.ndarray
    periods_done: int
    period: float
    n_rhs: int
    n_accepted: int
    n_rejected: int

    @property
    def completed(self) -> bool:
        return self.status == "completed"


def stroboscopic_map(
    scenario,
    *,
    periods: int | None = None,
    record_from: int | None = None,
    y0: Any = None,
    t0: float = 0.0,
    rtol: float | None = None,
    atol: float | None = None,
    method: str | None = None,
) -> StroboscopicResult:
    """Integrate ``periods`` forcing periods from ``(t0, y0)``; keep the samples after
    ``record_from`` periods.

    Defaults come from the scenario (``sweep.periods``, ``sweep.record_from``,
    ``simulation.rtol/atol/integrator``, ``initial``). The integrator lands on every period,
    the transient included, so the steps are the same whatever ``record_from`` is.
    """
    periods = int(scenario.sweep.periods if periods is None else periods)
    record_from = int(scenario.sweep.record_from if record_from is None else record_from)
    if not 0 <= record_from < periods:
        raise ValueError(f"record_from = {record_from} must lie in [0, periods = {periods})")
    T = forcing_period(scenario)
    rtol, atol, code = _tolerances(scenario, rtol, atol, method)
    rhs, events, jump, p, dirs, n_state = rig_equations(scenario)
    y = _start_state(scenario, y0, n_state)
    n_all = np.arange(1, periods + 1)
    t_eval = t0 + n_all * T
    out = I.integrate(rhs, events, jump, K.N_EVENTS, dirs, t0, y, 0, p, t_eval, rtol,
                      np.array([atol]), code, 0.0, np.inf, scenario.simulation.max_steps, True, 16)
    m = int(out.n_out)
    keep = slice(record_from, m) if m > record_from else slice(0, 0)
    return StroboscopicResult(
        n=n_all[keep], t=t_eval[keep], y=np.ascontiguousarray(out.y[keep, :8]),
        status=_status_name(int(out.status)) if int(out.status) != I.DIVERGED else "diverged",
        t_final=float(out.t_final), y_final=out.y_final[:8].copy(), periods_done=m, period=T,
        n_rhs=int(out.n_rhs), n_accepted=int(out.n_accepted), n_rejected=int(out.n_rejected))


@dataclass(frozen=True)
class SectionResult:
    """Crossings of a Poincare hyperplane and the orbit sampled on a time grid.

    Attributes:
        t: crossing times after ``t_record``, s, shape (m,).
        points: states at the crossings (8-D), shape (m, 8).
        t_orbit: output times, s, shape (q,) (the phase plane), from ``t_record`` on.
        y_orbit: states there, shape (q, 8).
        status: as in :class:`StroboscopicResult`.
        n_crossings: every crossing located (also those past the event log's capacity).
    """

    t: np.ndarray
    points: np.ndarray
    t_orbit: np.ndarray
    y_orbit: np.ndarray
    status: str
    n_crossings: int


def poincare_section(
    scenario,
    section: Hyperplane,
    *,
    t_end: float,
    t_record: float = 0.0,
    dt_output: float | None = None,
    y0: Any = None,
    t0: float = 0.0,
    rtol: float | None = None,
    atol: float | None = None,
    method: str | None = None,
    max_crossings: int = 200_000,
) -> SectionResult:
    """Event-located crossings of ``section`` (sense ``section.direction``) in [t_record, t_end].

    ``dt_output`` (s, default ``simulation.dt_output``) samples the orbit over the same window
    for phase-plane plots (dense output, no effect on the steps).
    """
    if section.normal.size > 8:
        raise ValueError("a section normal has at most 8 components (the rig's state)")
    rtol, atol, code = _tolerances(scenario, rtol, atol, method)
    rhs, events, jump, p, dirs, n_state = rig_equations(scenario, section)
    y = _start_state(scenario, y0, n_state)
    dt = float(scenario.simulation.dt_output if dt_output is None else dt_output)
    t_orbit = np.arange(max(t_record, t0), t_end, dt)
    t_orbit = np.append(t_orbit, t_end) if t_orbit.size == 0 or t_orbit[-1] < t_end else t_orbit
    out = I.integrate(rhs, events, jump, K.N_EVENTS, dirs, t0, y, 0, p, t_orbit, rtol,
                      np.array([atol]), code, 0.0, np.inf, scenario.simulation.max_steps, False,
                      max_crossings)
    n_ev = min(int(out.n_events), out.event_t.size)
    ev_t, ev_k, ev_y = out.event_t[:n_ev], out.event_k[:n_ev], out.event_y[:n_ev]
    sel = (ev_k == K.EV_SECTION) & (ev_t >= t_record)
    status = int(out.status)
    return SectionResult(
        t=ev_t[sel].copy(), points=np.ascontiguousarray(ev_y[sel, :8]),
        t_orbit=t_orbit[: out.n_out], y_orbit=np.ascontiguousarray(out.y[: out.n_out, :8]),
        status="diverged" if status == I.DIVERGED else _status_name(status),
        n_crossings=int(np.sum(ev_k == K.EV_SECTION)) if n_ev == out.n_events else n_ev)
