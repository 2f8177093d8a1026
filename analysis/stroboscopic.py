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

Both go through :func:`pendulab.integrator.rig.integrate_rig` with ``analysis=True`` (the
kernel's analysis path for smooth friction and a bilateral cable; slack cables and LuGre run on
the kernel's general path). The exact stick-slip model needs the reference backend's own event
loop and is not offered here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pendulab.errors import ScenarioError
from pendulab.integrator.dopri import METHODS
from pendulab.integrator.rig import integrate_rig, rig_equations
from pendulab.models import kernel as K

from .forcing import forcing_period
from .poincare import Hyperplane

__all__ = [
    "StroboscopicResult",
    "SectionResult",
    "forcing_period",
    "stroboscopic_map",
    "poincare_section",
    "rig_equations",
]


def _compiled_method(scenario, method: str | None) -> str:
    method = method or scenario.simulation.integrator
    if method not in METHODS:
        raise ScenarioError(f"scenario key 'simulation.integrator' = {method!r}: the analyses run "
                         f"on the compiled kernel ({', '.join(sorted(METHODS))})")
    return method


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
    n_all = np.arange(1, periods + 1)
    t_eval = t0 + n_all * T
    run = integrate_rig(scenario, t_eval, y0, t0=t0, land_on_eval=True,
                        method=_compiled_method(scenario, method), rtol=rtol, atol=atol,
                        event_capacity=16, analysis=True)
    m = run.t.size
    keep = slice(record_from, m) if m > record_from else slice(0, 0)
    return StroboscopicResult(
        n=n_all[keep], t=t_eval[keep], y=np.ascontiguousarray(run.y[keep, :8]),
        status=run.status, t_final=float(run.t_final), y_final=run.y_final[:8].copy(),
        periods_done=m, period=T, n_rhs=run.n_rhs, n_accepted=run.n_accepted,
        n_rejected=run.n_rejected)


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
    dt = float(scenario.simulation.dt_output if dt_output is None else dt_output)
    t_orbit = np.arange(max(t_record, t0), t_end, dt)
    t_orbit = np.append(t_orbit, t_end) if t_orbit.size == 0 or t_orbit[-1] < t_end else t_orbit
    run = integrate_rig(scenario, t_orbit, y0, t0=t0, section=section,
                        method=_compiled_method(scenario, method), rtol=rtol, atol=atol,
                        event_capacity=max_crossings, analysis=True)
    ev = run.events
    sel = (ev.kind == K.EV_SECTION) & (ev.t >= t_record)
    n_logged = ev.t.size
    return SectionResult(
        t=ev.t[sel].copy(), points=np.ascontiguousarray(ev.y[sel, :8]),
        t_orbit=run.t, y_orbit=np.ascontiguousarray(run.y[:, :8]), status=run.status,
        n_crossings=(int(np.sum(ev.kind == K.EV_SECTION)) if n_logged == ev.n_located
                     else n_logged))
