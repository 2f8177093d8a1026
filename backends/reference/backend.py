"""The reference backend: the generated equations integrated by the compiled RK integrator.

``simulation.integrator = "dopri5" | "dop853"`` (compiled, :mod:`pendulab.integrator.dopri`) or
``"scipy"`` / ``"scipy_dop853"`` / ``"scipy_lsoda"`` (scipy's ``solve_ivp`` on the same compiled
right-hand side, an independent cross-check of the integrator and of the hybrid event logic),
both through :func:`pendulab.integrator.rig.integrate_rig`.
"""

from __future__ import annotations

import dataclasses
import time as _time

import numpy as np

from pendulab.backend import (
    CAPABILITIES,
    Backend,
    Option,
    initial_vector,
    non_negative,
    output_times,
    positive,
)
from pendulab.integrator.rig import (
    BUDGET_EXCEEDED,
    EventLog,
    RigRun,
    full_state,
    integrate_rig,
)
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.friction.stick_slip import ss_initial_mode
from pendulab.models.parameters import pack
from pendulab.scenario import Scenario

OPTIONS = {
    "first_step": Option(float, 0.0, non_negative, "initial step (s); 0: automatic"),
    "max_step": Option(float, np.inf, positive, "largest step (s); inf: unbounded",
                       allow_inf=True),
    "land_on_eval": Option(bool, False, None, "step exactly onto every output time"),
}


def trajectory_from_raw(scenario: Scenario, raw: RigRun, wall_time: float,
                        backend: str = "reference", engine_version: str = ""):
    """The Trajectory of a run: states, the kernel's diagnostics (tensions, powers, energy)."""
    from pendulab.trajectory import make_trajectory

    n = raw.t.size
    diag = np.zeros((n, 16))
    if n:
        diagnostics = K.reference_functions(raw.p)[3]  # compiles only what the run uses
        diagnostics(raw.t, np.ascontiguousarray(raw.y), raw.modes.astype(np.int64), raw.p,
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
    link = np.zeros(n)
    conn = int(raw.p[P.CONNECTION])
    if n and conn == 0:  # the spring link: k l2 + c l2', as K.link_tensions, nothing to compile
        link = raw.p[P.K] * raw.y[:, 1] + raw.p[P.C] * raw.y[:, 5]
    elif n and conn == 1:
        K.link_tensions(raw.t, np.ascontiguousarray(raw.y), raw.modes.astype(np.int64), raw.p,
                        link)
    extra["link_tension"] = (link, "N")
    extra["link_slack"] = ((raw.modes & K.LINK_SLACK) != 0, "1")
    kinds = raw.events.kind
    n_slack_events = int(np.sum(kinds == K.EV_CABLE)) if kinds.size else 0
    n_link_events = int(np.sum(kinds == K.EV_LINK)) if kinds.size else 0
    return make_trajectory(
        scenario, raw.t, raw.y[:, :8], X0=diag[:, 0], tension=diag[:, 3],
        friction=diag[:, 4], F_em=diag[:, 5], energy=diag[:, 6], status=raw.status,
        backend=backend, engine_version=engine_version, wall_time=wall_time,
        positions=pos, slack=slack_mode | (diag[:, 3] < 0), extra=extra,
        attrs={"n_rhs": raw.n_rhs, "n_accepted": raw.n_accepted,
               "n_rejected": raw.n_rejected, "t_final": raw.t_final,
               "integrator": scenario.simulation.integrator,
               "rtol": scenario.simulation.rtol, "atol": scenario.simulation.atol,
               "cable_events": n_slack_events, "link_events": n_link_events,
               "min_tension": float(np.min(diag[:, 3])) if n else float("nan")})


def integrate_stick_slip(scenario: Scenario, t_eval: np.ndarray, y0: np.ndarray,
                         **opts) -> RigRun:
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
    return integrate_rig(scenario, t_eval, y, mode0=mode0, **opts)


CHUNK = 200.0  # s of simulated time per compiled call in long runs (for the progress bar)


def integrate_chunked(scenario: Scenario, t: np.ndarray, y0: np.ndarray, **opts) -> RigRun:
    """:func:`~pendulab.integrator.rig.integrate_rig` in pieces of ``CHUNK`` simulated seconds,
    with a progress bar.

    The piece boundaries depend only on t_start (not on the output times or on whether a bar
    is shown), so a run gives the same numbers with and without progress display.
    """
    from pendulab.progress import bar

    t0, t1 = float(t[0]), float(t[-1])
    if t1 - t0 <= CHUNK or scenario.simulation.integrator.startswith("scipy"):
        return integrate_rig(scenario, t, y0, **opts)
    edges = [t0 + CHUNK * k for k in range(int(np.ceil((t1 - t0) / CHUNK)))] + [t1]
    pieces: list[RigRun] = []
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
                pieces[-1] = dataclasses.replace(pieces[-1], status=BUDGET_EXCEEDED)
                break
            raw = integrate_rig(scenario, te_run, y, mode0=mode, t0=a, **opts)
            if ext and raw.t.size and raw.t[-1] == b:
                raw = dataclasses.replace(raw, t=raw.t[:-1], y=raw.y[:-1], modes=raw.modes[:-1])
            pieces.append(raw)
            pb.update(b - a)
            if raw.status != "completed":
                break
            y, mode = raw.y_final, raw.mode_final
    last = pieces[-1]
    events = EventLog(np.concatenate([r.events.t for r in pieces]),
                      np.concatenate([r.events.kind for r in pieces]),
                      np.concatenate([r.events.y for r in pieces]),
                      sum(r.events.n_located for r in pieces))
    return RigRun(
        t=np.concatenate([r.t for r in pieces]), y=np.concatenate([r.y for r in pieces]),
        modes=np.concatenate([r.modes for r in pieces]), status=last.status,
        t_final=last.t_final, y_final=last.y_final, mode_final=last.mode_final, events=events,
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
        integrate = (integrate_stick_slip if scenario.friction.model == "stick_slip"
                     else integrate_chunked)
        # wall_time is the integration's: a run that ends at its start time compiles (or loads
        # from numba's cache) every kernel the real run calls, outside the timer
        start = _time.perf_counter()
        integrate(scenario, t[:1], y0, **opts)
        compile_time = _time.perf_counter() - start
        start = _time.perf_counter()
        opts["deadline"] = start + scenario.simulation.max_wall_time
        raw = integrate(scenario, t, y0, **opts)
        wall = _time.perf_counter() - start
        import numba

        traj = trajectory_from_raw(scenario, raw, wall,
                                   engine_version=f"numba {numba.__version__}")
        traj.attrs["compile_time"] = compile_time
        return traj
