"""The rig on scipy's ``solve_ivp``: an independent check of the compiled kernel.

``simulation.integrator = "scipy" | "scipy_dop853" | "scipy_lsoda"`` (RK45, DOP853, LSODA)
integrates the same compiled right-hand side from event to event; the compiled events and jumps
keep the same hybrid logic (slack cable, stick-slip). Reached through
:func:`pendulab.integrator.rig.integrate_rig` only.
"""

from __future__ import annotations

import time

import numpy as np

from pendulab.models import kernel as K

from .results import EventLog, RigEquations, RigRun, status_name

SCIPY_METHODS = {"scipy": "RK45", "scipy_dop853": "DOP853", "scipy_lsoda": "LSODA"}


class _OutOfTime(Exception):
    """The wall-clock deadline of a run passed (raised inside the right-hand side)."""


def integrate_scipy(eq: RigEquations, y, mode: int, t0: float, t_eval: np.ndarray, rtol: float,
                    atol: float, method: str, first_step: float, max_step: float,
                    max_steps: int, deadline: float | None = None) -> RigRun:
    """solve_ivp from event to event on ``eq`` (see :func:`.rig.integrate_rig`); past
    ``deadline`` (``time.perf_counter``) the run stops with status "budget_exceeded"."""
    from scipy.integrate import solve_ivp

    name = SCIPY_METHODS[method]
    p = eq.p
    n = y.size
    ys = np.full((t_eval.size, n), np.nan)
    modes = np.zeros(t_eval.size, dtype=np.int64)
    g = np.zeros(K.N_EVENTS)
    ev_t, ev_k, ev_y = [], [], []
    n_rhs = 0
    t = t0
    status = "completed"

    def make_event(k):
        def ev(tt, yy):
            eq.events(tt, yy, p, mode, g)
            return g[k]
        ev.terminal = True
        ev.direction = float(eq.directions[k])
        return ev

    t_end = t_eval[-1]
    while t < t_end:
        def f(tt, yy, _m=mode):
            if deadline is not None and time.perf_counter() > deadline:
                raise _OutOfTime
            d = np.empty_like(yy)
            eq.rhs(tt, yy, p, _m, d)
            return d
        evs = [make_event(k) for k in range(K.N_EVENTS)]
        # an event that sits at the restart time (the one that just fired) is ignored for a
        # short blind interval, as the compiled kernel's re-fire window does
        eq.events(t, y, p, mode, g)
        active = [e for k, e in enumerate(evs) if abs(g[k]) > 1e-12 * (1 + abs(g[k]))]
        seg_end = t_end
        if len(active) < len(evs):
            seg_end = min(t_end, t + 1e-6 * max(1.0, abs(t)))
        te = t_eval[(t_eval >= t) & (t_eval <= seg_end)]
        kw = {"first_step": first_step} if first_step > 0 else {}
        try:
            sol = solve_ivp(f, (t, seg_end), y, method=name, t_eval=te, rtol=rtol, atol=atol,
                            events=active, max_step=max_step, dense_output=True, **kw)
        except _OutOfTime:
            status = "budget_exceeded"
            if te.size and te[0] == t:  # the sample at the segment's start is already known
                k0 = int(np.searchsorted(t_eval, t))
                ys[k0], modes[k0] = y, mode
            break
        n_rhs += sol.nfev
        sol_t = np.asarray(sol.t, dtype=float)
        if sol_t.size:
            idx = np.searchsorted(t_eval, sol_t)
            ys[idx] = np.asarray(sol.y).T
            modes[idx] = mode
        if not np.all(np.isfinite(np.asarray(sol.y))) or sol.status == -1:
            status = "diverged"
            break
        if sol.status != 1:
            t = seg_end
            y = sol.sol(t) if sol.sol is not None else y
            if seg_end >= t_end:
                break
            continue
        # the event that fired: the earliest among the active ones
        times = [(e_t[0], i) for i, e_t in enumerate(sol.t_events) if e_t.size]
        te_, i = min(times)
        k = [kk for kk, e in enumerate(evs) if e in active][i]
        y = sol.y_events[i][0].copy()
        t = te_
        ev_t.append(t)
        ev_k.append(k)
        new = eq.jump(t, y, p, mode, k)
        ev_y.append(y.copy())
        if new < 0:
            status = status_name(-new)
            break
        mode = new
        if n_rhs > 12 * max_steps:  # solve_ivp does not report its steps: bound evaluations
            status = "failed: maximum number of steps reached"
            break
    keep = np.isfinite(ys[:, 0])
    events = EventLog(np.array(ev_t), np.array(ev_k, dtype=int), np.array(ev_y).reshape(-1, n),
                      len(ev_t))
    return RigRun(
        t=t_eval[keep], y=ys[keep], modes=modes[keep], status=status, t_final=t, y_final=y,
        mode_final=mode, events=events, n_rhs=n_rhs, n_accepted=-1, n_rejected=-1, p=p)
