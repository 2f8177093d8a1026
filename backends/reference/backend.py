"""The reference backend: the generated equations integrated by the compiled RK integrator.

``integrator = "dopri5" | "dop853"`` (compiled, :mod:`.integrator`) or ``"scipy"`` /
``"scipy_dop853"`` / ``"scipy_lsoda"`` (scipy's ``solve_ivp`` on the same compiled right-hand
side, an independent cross-check of the integrator and of the hybrid event logic).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np
from pendulab.models import kernel as K
from pendulab.models.friction.stick_slip import ss_initial_mode
from pendulab.models.parameters import pack

from pendulab.backend import (
    CAPABILITIES,
    Backend,
    Option,
    initial_vector,
    non_negative,
    output_times,
    positive,
)
from pendulab.scenario import Scenario

OPTIONS = {
    "first_step": Option(float, 0.0, non_negative, "initial step (s); 0: automatic"),
    "max_step": Option(float, np.inf, positive, "largest step (s); inf: unbounded",
                       allow_inf=True),
    "land_on_eval": Option(bool, False, None, "step exactly onto every output time"),
}

STATUS_NAMES = {0: "completed", K.STATUS_L1_LOWER: "l1_lower_bound",
                K.STATUS_L1_UPPER: "l1_upper_bound"}


@dataclass
class RawResult:
    """What the integrator returns, before it becomes a Trajectory."""

    t: np.ndarray
    y: np.ndarray  # (n_out, n_state)
    modes: np.ndarray
    status: str
    t_final: float
    y_final: np.ndarray
    mode_final: int
    event_t: np.ndarray
    event_k: np.ndarray
    event_y: np.ndarray
    n_rhs: int
    n_accepted: int
    n_rejected: int
    p: np.ndarray


def full_state(packed, y8: np.ndarray) -> np.ndarray:
    y = np.zeros(packed.n_state)
    y[:8] = y8
    return y


BUDGET_EXCEEDED = "budget_exceeded"
#: accepted steps of the calibration call that measures the compiled loop's step rate
CALIBRATION_STEPS = 2000


class _OutOfTime(Exception):
    """The wall-clock deadline of a run passed (raised inside the scipy right-hand side)."""


def _compiled_within(call, max_steps: int, deadline: float | None):
    """Run ``call(max_steps)`` (the compiled integrator) so that it ends near ``deadline``
    (a ``time.perf_counter`` value; None: unbounded): numba cannot read a clock, so a short
    calibration call measures the steps per second and the run gets the steps the remaining
    time allows. Returns (output, whether the step budget, not ``max_steps``, ended it)."""
    from . import integrator as I

    if deadline is None:
        return call(max_steps), False
    for _ in range(2):  # the first call may include loading the compiled code
        start = _time.perf_counter()
        out = call(min(max_steps, CALIBRATION_STEPS))
        elapsed = _time.perf_counter() - start
        if out.status != I.MAX_STEPS or max_steps <= CALIBRATION_STEPS:
            return out, False  # finished within the calibration: that is the run
        if elapsed < 0.5:
            break
    rate = out.n_accepted / max(elapsed, 1e-9)
    budget = int(rate * max(deadline - _time.perf_counter(), 0.0))
    if budget >= max_steps:
        return call(max_steps), False
    out = call(max(budget, 1))
    return out, out.status == I.MAX_STEPS


def integrate_scenario(scenario: Scenario, t_eval: np.ndarray, y0: np.ndarray, *,
                       section=None, mode0: int = 0, land_on_eval: bool = False,
                       first_step: float = 0.0, max_step: float = np.inf,
                       t0: float | None = None, method: str | None = None,
                       rtol: float | None = None, atol: float | None = None,
                       event_capacity: int = 100_000,
                       deadline: float | None = None) -> RawResult:
    """Integrate the reference model from ``y0`` (8-vector or full state) over ``t_eval``.

    ``deadline`` (a ``time.perf_counter`` value) bounds the wall time: a run still going then
    stops with status ``"budget_exceeded"`` and the samples it reached."""
    from pendulab.models.parameters import pack

    packed = pack(scenario, section)
    y0 = np.asarray(y0, dtype=float)
    y = full_state(packed, y0[:8]) if y0.size == 8 else y0.copy()
    sim = scenario.simulation
    method = method or sim.integrator
    rtol = sim.rtol if rtol is None else rtol
    atol = sim.atol if atol is None else atol
    t0 = float(t_eval[0]) if t0 is None else t0
    if method.startswith("scipy"):
        return _integrate_scipy(packed.p, y, mode0, t0, t_eval, rtol, atol, method,
                                first_step, max_step, sim.max_steps, deadline)
    from . import integrator as I

    t_eval = np.asarray(t_eval, dtype=float)

    def call(max_steps: int):
        return I.integrate(K.rhs, K.events, K.jump, K.N_EVENTS, K.DIRECTIONS, t0, y, mode0,
                           packed.p, t_eval, rtol, atol, I.METHODS[method], first_step,
                           max_step, max_steps, land_on_eval, event_capacity)

    out, out_of_budget = _compiled_within(call, sim.max_steps, deadline)
    raw = _raw_from_compiled(out, t_eval, packed.p)
    if out_of_budget:
        raw.status = BUDGET_EXCEEDED
    return raw


def _status_name(code: int) -> str:
    from . import integrator as I

    if code in STATUS_NAMES:
        return STATUS_NAMES[code]
    if code == I.DIVERGED:
        return "diverged"
    if code == I.MAX_STEPS:
        return "failed: maximum number of steps reached"
    if code == I.STEP_TOO_SMALL:
        return "failed: step size too small"
    return f"failed: status {code}"


def _raw_from_compiled(out, t_eval, p) -> RawResult:
    res = out
    n = res.n_out
    return RawResult(
        t=np.asarray(t_eval)[:n], y=res.y[:n], modes=res.modes[:n],
        status=_status_name(res.status), t_final=res.t_final, y_final=res.y_final,
        mode_final=res.mode_final, event_t=res.event_t[: res.n_events],
        event_k=res.event_k[: res.n_events], event_y=res.event_y[: res.n_events],
        n_rhs=res.n_rhs, n_accepted=res.n_accepted, n_rejected=res.n_rejected, p=p)


def _integrate_scipy(p, y, mode, t0, t_eval, rtol, atol, method, first_step, max_step,
                     max_steps, deadline=None) -> RawResult:
    """solve_ivp from event to event; the compiled events/jump keep the same hybrid logic."""
    from scipy.integrate import solve_ivp

    name = {"scipy": "RK45", "scipy_dop853": "DOP853", "scipy_lsoda": "LSODA"}[method]
    t_eval = np.asarray(t_eval, dtype=float)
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
            K.events(tt, yy, p, mode, g)
            return g[k]
        ev.terminal = True
        ev.direction = float(K.DIRECTIONS[k])
        return ev

    t_end = t_eval[-1]
    while t < t_end:
        def f(tt, yy, _m=mode):
            if deadline is not None and _time.perf_counter() > deadline:
                raise _OutOfTime
            d = np.empty_like(yy)
            K.rhs(tt, yy, p, _m, d)
            return d
        evs = [make_event(k) for k in range(K.N_EVENTS)]
        # an event that sits at the restart time (the one that just fired) is ignored for a
        # short blind interval, as the compiled kernel's re-fire window does
        K.events(t, y, p, mode, g)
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
            status = BUDGET_EXCEEDED
            at_start = te[:1] == t  # the sample at the segment's start is already known
            if at_start.any():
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
        new = K.jump(t, y, p, mode, k)
        ev_y.append(y.copy())
        if new < 0:
            status = STATUS_NAMES[-new]
            break
        mode = new
        if n_rhs > 12 * max_steps:  # solve_ivp does not report its steps: bound evaluations
            status = "failed: maximum number of steps reached"
            break
    keep = np.isfinite(ys[:, 0])
    return RawResult(
        t=t_eval[keep], y=ys[keep], modes=modes[keep], status=status, t_final=t,
        y_final=y, mode_final=mode, event_t=np.array(ev_t), event_k=np.array(ev_k, dtype=int),
        event_y=np.array(ev_y).reshape(-1, n), n_rhs=n_rhs, n_accepted=-1,
        n_rejected=-1, p=p)


def trajectory_from_raw(scenario: Scenario, raw: RawResult, wall_time: float,
                        backend: str = "reference", engine_version: str = ""):
    from pendulab.trajectory import make_trajectory

    n = raw.t.size
    diag = np.zeros((n, 16))
    if n:
        K.diagnostics(raw.t, np.ascontiguousarray(raw.y), raw.modes.astype(np.int64), raw.p,
                      diag)
    slack_mode = (raw.modes & K.SLACK) != 0
    pos = None
    if scenario.rig.cable == "unilateral":
        from pendulab.models import geometry

        g = geometry.positions(raw.y[:, :4].T, diag[:, 0], scenario.rig.s, scenario.rig.Ln,
                               scenario.rig.l20, yM=diag[:, 11])
        pos = {k: getattr(g, k) for k in ("xM", "yM", "x1", "y1", "x2", "y2")}
    extra = {
        "l1_ddot": (diag[:, 7], "m/s^2"),
        "power_friction": (diag[:, 13], "W"),
        "power_damping": (diag[:, 14], "W"),
        "power_em": (diag[:, 15], "W"),
        "yM_dot": (diag[:, 12], "m/s"),
    }
    n_slack_events = int(np.sum(raw.event_k == K.EV_CABLE)) if raw.event_k.size else 0
    return make_trajectory(
        scenario, raw.t, raw.y[:, :8], X0=diag[:, 0], tension=diag[:, 3],
        friction=diag[:, 4], F_em=diag[:, 5], energy=diag[:, 6], status=raw.status,
        backend=backend, engine_version=engine_version, wall_time=wall_time,
        positions=pos, slack=slack_mode | (diag[:, 3] < 0), extra=extra,
        attrs={"n_rhs": raw.n_rhs, "n_accepted": raw.n_accepted,
               "n_rejected": raw.n_rejected, "t_final": raw.t_final,
               "integrator": scenario.simulation.integrator,
               "rtol": scenario.simulation.rtol, "atol": scenario.simulation.atol,
               "cable_events": n_slack_events,
               "min_tension": float(np.min(diag[:, 3])) if n else float("nan")})


def integrate_stick_slip(scenario: Scenario, t_eval: np.ndarray, y0: np.ndarray,
                         **opts) -> RawResult:
    """Integrate a ``friction.model = "stick_slip"`` scenario on the compiled integrator.

    The initial mode follows from y0 (a bearing at rest starts stuck if its static capacity holds
    it; ``stick_slip.ss_initial_mode``). Its ``modes`` carry the stick flags and its events
    (indices 4, 5) the switching times.
    """
    packed = pack(scenario)
    t_eval = np.array(t_eval, dtype=float)  # writable, contiguous: the kernel's signature
    y0 = np.asarray(y0, dtype=float)
    y = full_state(packed, y0[:8]) if y0.size == 8 else y0.copy()
    t0 = float(t_eval[0])
    mode0 = int(opts.pop("mode0", -1))
    if mode0 < 0:
        mode0 = int(ss_initial_mode(t0, y, packed.p))
    return integrate_scenario(scenario, t_eval, y, mode0=mode0, **opts)


CHUNK = 200.0  # s of simulated time per compiled call in long runs (for the progress bar)


def integrate_chunked(scenario: Scenario, t: np.ndarray, y0: np.ndarray, **opts) -> RawResult:
    """``integrate_scenario`` in pieces of ``CHUNK`` simulated seconds, with a progress bar.

    The piece boundaries depend only on t_start (not on the output times or on whether a bar
    is shown), so a run gives the same numbers with and without progress display.
    """
    from pendulab.progress import bar

    t0, t1 = float(t[0]), float(t[-1])
    if t1 - t0 <= CHUNK or scenario.simulation.integrator.startswith("scipy"):
        return integrate_scenario(scenario, t, y0, **opts)
    edges = [t0 + CHUNK * k for k in range(int(np.ceil((t1 - t0) / CHUNK)))] + [t1]
    pieces: list[RawResult] = []
    y = np.asarray(y0, dtype=float)
    mode = 0
    with bar(t1 - t0, desc=f"reference {scenario.full_name}", unit="s") as pb:
        for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            sel = (t >= a) & (t <= b) if k == 0 else (t > a) & (t <= b)
            te = t[sel]
            ext = te.size == 0 or te[-1] < b
            te_run = np.append(te, b) if ext else te
            deadline = opts.get("deadline")
            if pieces and deadline is not None and _time.perf_counter() > deadline:
                pieces[-1].status = BUDGET_EXCEEDED
                break
            raw = integrate_scenario(scenario, te_run, y, mode0=mode, t0=a, **opts)
            if ext and raw.t.size and raw.t[-1] == b:
                raw.t, raw.y, raw.modes = raw.t[:-1], raw.y[:-1], raw.modes[:-1]
            pieces.append(raw)
            pb.update(b - a)
            if raw.status != "completed":
                break
            y, mode = raw.y_final, raw.mode_final
    last = pieces[-1]
    return RawResult(
        t=np.concatenate([r.t for r in pieces]), y=np.concatenate([r.y for r in pieces]),
        modes=np.concatenate([r.modes for r in pieces]), status=last.status,
        t_final=last.t_final, y_final=last.y_final, mode_final=last.mode_final,
        event_t=np.concatenate([r.event_t for r in pieces]),
        event_k=np.concatenate([r.event_k for r in pieces]),
        event_y=np.concatenate([r.event_y for r in pieces]),
        n_rhs=sum(r.n_rhs for r in pieces), n_accepted=sum(r.n_accepted for r in pieces),
        n_rejected=sum(r.n_rejected for r in pieces), p=last.p)


class ReferenceBackend(Backend):
    """The verified reference ODE (compiled Dormand-Prince / DOP853, or scipy)."""

    name = "reference"
    # every capability but stick-slip on a unilateral cable (the stick-slip integrator
    # switches between taut-cable modes only)
    capabilities = CAPABILITIES - {"unilateral_stick_slip"}
    OPTIONS = OPTIONS
    # adaptive: its accuracy is the scenario's rtol/atol, not an option
    ACCURATE_OPTIONS: dict = {}

    def simulate(self, scenario: Scenario, *, t_eval=None, initial_state=None):
        opts = self.check(scenario)
        t = output_times(scenario, t_eval)
        y0 = initial_vector(scenario, initial_state)
        start = _time.perf_counter()
        opts["deadline"] = start + scenario.simulation.max_wall_time
        if scenario.friction.model == "stick_slip":
            raw = integrate_stick_slip(scenario, t, y0, **opts)
        else:
            raw = integrate_chunked(scenario, t, y0, **opts)
        wall = _time.perf_counter() - start
        import numba

        return trajectory_from_raw(scenario, raw, wall, engine_version=f"numba {numba.__version__}")
