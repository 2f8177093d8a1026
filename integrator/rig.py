"""The one door into the compiled integrator for the rig: a scenario in, a :class:`RigRun` out.

The reference backend, the stroboscopic map, Poincare sections, the paper's model variants and
the Lyapunov spectra all integrate the rig through :func:`integrate_rig` (the Lyapunov QR loop,
which must call the compiled kernel from inside its own compiled loop, takes its equations,
parameter vector and status names from :func:`rig_equations` and :func:`status_name` here).

The equations are those of :mod:`pendulab.models.kernel` (state layout and modes there). With
``analysis=True`` a smooth-friction, bilateral-cable rig runs the kernel's analysis path
(``kernel.rhs_analysis``: the arithmetic the recorded orbit diagrams were computed with, and
no tension event: a bilateral cable's tension sign change only records, it never changes the
motion). ``simulation.integrator = "scipy" | "scipy_dop853" | "scipy_lsoda"`` runs scipy's
``solve_ivp`` on the same compiled functions (:mod:`.scipy_check`), an independent check of the
kernel and of the hybrid event logic.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from pendulab.errors import ScenarioError
from pendulab.models import kernel as K
from pendulab.models import parameters as P

from . import dopri
from .results import EventLog, RigEquations, RigRun, status_name

__all__ = ["integrate_rig", "RigRun", "EventLog", "RigEquations", "rig_equations",
           "status_name", "full_state", "analysis_path"]

TANGENT_UNCONTROLLED = 1e30
"""atol (m, rad, ...) that takes a component out of the step control: the tr J integral always,
the tangent vectors with ``tangent_control=False``."""


def analysis_path(scenario) -> bool:
    """True where the kernel's analysis path exists: smooth friction, bilateral cable, no
    m1-m2 rope that can go slack."""
    r = scenario.rig
    return (scenario.friction.model in ("none", "coulomb_viscous") and r.cable == "bilateral"
            and not (r.connection == "cable" and r.link == "unilateral"))


def rig_equations(scenario, section=None, *, analysis: bool = False, tangents: int = 0,
                  rhs: Any = None) -> RigEquations:
    """The kernel's functions and parameter vector for ``scenario``.

    ``section``: a Poincare hyperplane (``normal``, ``offset``, ``direction``), event 3.
    ``analysis``: the kernel's analysis path where it exists (:func:`analysis_path`); the
    exact stick-slip model is refused there (it needs the reference backend's event loop).
    ``tangents``: k tangent vectors (``kernel.tangent_rhs``). ``rhs``: a compiled right-hand
    side of the kernel's signature in place of ``kernel.rhs`` (the paper's model variants).
    """
    from pendulab.models.parameters import pack

    if analysis and scenario.friction.model == "stick_slip":
        raise ScenarioError("scenario key 'friction.model' = 'stick_slip': the exact stick-slip "
                         "model runs only through the reference backend; use "
                         "'coulomb_viscous' (tanh) for the analyses")
    if tangents and not analysis_path(scenario):
        raise ScenarioError(
            "the variational equations cover friction.model 'none'/'coulomb_viscous' with "
            "rig.cable = 'bilateral' (and rig.link = 'bilateral' for rig.connection = 'cable'); "
            f"got friction.model = {scenario.friction.model!r}, rig.cable = "
            f"{scenario.rig.cable!r}, rig.link = {scenario.rig.link!r}")
    if tangents and rhs is not None:
        raise ValueError("tangents are integrated with the kernel's own right-hand side only")
    packed = pack(scenario, section)
    p = packed.p
    if analysis and analysis_path(scenario):
        p[P.ANALYSIS_PATH] = 1.0
    directions = K.DIRECTIONS.copy()
    if section is not None:
        # the kernel's direction table is fixed (0 for the section); the sense is the caller's
        directions[K.EV_SECTION] = int(section.direction)
    # kernel.rhs would reach rhs_analysis through its branches; handing it over directly
    # saves 15-20 % of every call, and its scenario class's own compiled form ~10 % more. The
    # smooth-law variants keep a run that does not use the stick-slip law from compiling it.
    f, events, jump, _ = K.reference_functions(p)
    if tangents:
        f = K.tangent_rhs(p)
    elif rhs is not None:
        f = rhs
    return RigEquations(f, events, jump, p, directions, packed.n_state)


def full_state(packed, y8: np.ndarray) -> np.ndarray:
    """The kernel state of ``packed`` (``n_state``) with the 8-vector y8 and zeros after it."""
    y = np.zeros(packed.n_state)
    y[:8] = y8
    return y


def _start(scenario, y0, n_state: int) -> np.ndarray:
    from pendulab.backend import initial_vector

    if y0 is None:
        y8 = initial_vector(scenario, None)
    else:
        y0 = np.asarray(y0, dtype=float).ravel()
        if y0.size == n_state and n_state > 8:
            return y0.copy()
        if y0.size < 8:
            raise ValueError(f"y0: expected 8 or {n_state} values, got {y0.size}")
        y8 = y0[:8]
    y = np.zeros(n_state)
    y[:8] = y8
    return y


def _tangent_basis(tangents, k: int) -> np.ndarray:
    if np.ndim(tangents) == 0:
        return np.eye(8)[:, :k]
    basis = np.asarray(tangents, dtype=float)
    if basis.ndim != 2 or basis.shape[0] != 8:
        raise ValueError(f"tangents: an int k or an (8, k) basis, got shape {basis.shape}")
    return basis


BUDGET_EXCEEDED = "budget_exceeded"
#: accepted steps of the calibration call that measures the compiled loop's step rate
CALIBRATION_STEPS = 2000


def _within(call, max_steps: int, deadline: float | None):
    """``call(max_steps)`` (the compiled integrator) bounded to end near ``deadline``: numba
    cannot read a clock, so a short calibration call measures the steps per second and the
    run gets the steps the remaining time allows. Returns (output, whether the time budget,
    not ``max_steps``, ended it)."""
    if deadline is None:
        return call(max_steps), False
    for _ in range(2):  # the first call may include loading the compiled code
        start = time.perf_counter()
        out = call(min(max_steps, CALIBRATION_STEPS))
        elapsed = time.perf_counter() - start
        if out.status != dopri.MAX_STEPS or max_steps <= CALIBRATION_STEPS:
            return out, False  # finished within the calibration: that is the run
        if elapsed < 0.5:
            break
    rate = out.n_accepted / max(elapsed, 1e-9)
    budget = int(rate * max(deadline - time.perf_counter(), 0.0))
    if budget >= max_steps:
        return call(max_steps), False
    out = call(max(budget, 1))
    return out, out.status == dopri.MAX_STEPS


def integrate_rig(
    scenario,
    t_eval,
    y0=None,
    *,
    t0: float | None = None,
    mode0: int = 0,
    section=None,
    land_on_eval: bool = False,
    tangents: int | np.ndarray = 0,
    tangent_control: bool = True,
    first_step: float = 0.0,
    max_step: float = np.inf,
    method: str | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    event_capacity: int = 100_000,
    analysis: bool = False,
    rhs: Any = None,
    deadline: float | None = None,
) -> RigRun:
    """Integrate the rig of ``scenario`` from ``(t0, y0)`` to ``t_eval[-1]`` (s).

    ``t_eval``: sorted output times (s), ``t_eval[0] >= t0``; ``t0`` defaults to ``t_eval[0]``.
    ``y0``: the 8-vector [l1, l2, phi1, phi2, rates] (m, rad, m/s, rad/s) or the full kernel
    state; default the scenario's initial state. ``mode0``: the kernel mode to start in.
    ``land_on_eval``: every step that would pass an output time ends on it (stroboscopic
    sampling). ``tangents``: k (the first k unit vectors) or an (8, k) basis of tangent vectors
    integrated with the state, in the step control unless ``tangent_control=False``.
    ``first_step`` (s, 0: automatic), ``max_step`` (s), ``method``, ``rtol``, ``atol``: default
    the scenario's ``simulation`` block. ``event_capacity``: events logged (all are counted).
    ``analysis`` and ``rhs``: see :func:`rig_equations`. ``deadline`` (a
    ``time.perf_counter`` value; None: unbounded) bounds the wall time: a run still going then
    stops with status ``"budget_exceeded"`` and the samples it reached.
    """
    sim = scenario.simulation
    method = method or sim.integrator
    rtol = float(sim.rtol if rtol is None else rtol)
    atol = float(sim.atol if atol is None else atol)
    t_eval = np.array(t_eval, dtype=float).ravel()  # a copy: read-only arrays welcome
    t0 = float(t_eval[0]) if t0 is None else float(t0)
    k = int(tangents) if np.ndim(tangents) == 0 else int(np.shape(tangents)[-1])
    eq = rig_equations(scenario, section, analysis=analysis, tangents=k, rhs=rhs)
    y = _start(scenario, y0, eq.n_state)
    if method.startswith("scipy"):
        if k or rhs is not None:
            raise ScenarioError(f"scenario key 'simulation.integrator' = {method!r}: tangents and "
                             "model variants run on the compiled kernel only")
        from .scipy_check import integrate_scipy

        return integrate_scipy(eq, y, mode0, t0, t_eval, rtol, atol, method, first_step,
                               max_step, sim.max_steps, deadline)
    atol_arr = np.array([atol])
    if k:
        Y = np.zeros(K.tangent_size(k))
        Y[:8] = y[:8]
        Y[8:8 + 8 * k] = _tangent_basis(tangents, k).ravel()
        atol_arr = np.full(Y.size, atol)
        atol_arr[-1] = TANGENT_UNCONTROLLED
        if not tangent_control:
            atol_arr[8:8 + 8 * k] = TANGENT_UNCONTROLLED
        y = Y

    def call(max_steps: int):
        return dopri.solve(eq.rhs, t0, y, t_eval, eq.p, mode0=mode0, events=eq.events,
                           jump=eq.jump, n_events=K.N_EVENTS, directions=eq.directions,
                           method=method, rtol=rtol, atol=atol_arr, first_step=first_step,
                           max_step=max_step, max_steps=max_steps, land_on_eval=land_on_eval,
                           event_capacity=event_capacity)

    res, out_of_budget = _within(call, sim.max_steps, deadline)
    status = BUDGET_EXCEEDED if out_of_budget else status_name(res.status)
    n = eq.n_state
    extra: dict[str, Any] = {}
    if k:
        extra = {"tangents": res.y[:, 8:8 + 8 * k].reshape(-1, 8, k),
                 "tangents_final": res.y_final[8:8 + 8 * k].reshape(8, k).copy(),
                 "trace_integral": float(res.y_final[-1])}
    return RigRun(
        t=res.t, y=res.y[:, :n], modes=res.mode, status=status,
        t_final=res.t_final, y_final=res.y_final[:n].copy(), mode_final=res.mode_final,
        events=EventLog(res.event_t, res.event_index, res.event_y[:, :n], res.n_events_located),
        n_rhs=res.n_rhs, n_accepted=res.n_accepted, n_rejected=res.n_rejected, p=eq.p,
        **extra)
