"""Compiled adaptive Runge-Kutta integrator with dense output, events and jumps (numba).

Methods and step control follow scipy's ``integrate/_ivp/rk.py`` exactly: Dormand-Prince 5(4)
(``"dopri5"``, scipy's RK45) and DOP853 (``"dop853"``, with its 7th-order dense output and the 3
extra stages), ``SAFETY = 0.9``, ``MIN_FACTOR = 0.2``, ``MAX_FACTOR = 10``, error exponent
``-1 / (error_order + 1)``, scipy's ``select_initial_step`` and its RMS error norm with the scale
``atol + rtol * max(|y|, |y_new|)``. Without events and with ``land_on_eval=False`` the kernel takes
as many accepted/rejected steps and RHS evaluations as ``solve_ivp`` and agrees with its solution
to ~1e-12; step sizes agree to ~1e-8 relative only, because the error estimate is a sum with heavy
cancellation that numpy's BLAS adds up in another order. DOP853 skips the 3 dense-output stages in
steps whose only output is the step end. Tableaus are data (``tableaus.py``); there is one
stepping loop, compiled once per method. Integration runs forward in time only.

Dormand-Prince 5(4)'s stages and error norm run on its tableau frozen into the compiled code
(the generic loop's operations in its order, so the same bits), written out in the step loop
with its error norm and copies: a numba function that takes arrays, even one numba inlines,
counts references to them on entry and exit with atomic instructions that LLVM could not
prune across the integrator's calls, and those were about a quarter of a Fig. 9 run's time
(``perf`` on ``benchmarks/sweep_speed.py --cpu``).

The system is three numba-jitted functions (module-level ``@njit(cache=True)`` functions; the
project compiles everything with ``error_model="numpy"``: IEEE division, no exceptions)::

    rhs(t, y, p, mode, dydt) -> None        # writes dy/dt into dydt
    events(t, y, p, mode, g) -> None        # writes the n_events event values into g
    jump(t, y, p, mode, k) -> int           # at a located zero of event k: may modify y in place
                                            # (impact map), returns the new mode (>= 0) or -c to
                                            # stop with status c (c >= 1)

with ``t`` float64, ``y, p, dydt, g`` C-contiguous float64 1-D arrays and ``mode, k`` int64. An
event that is inactive in a mode writes a constant (e.g. 1.0). Use ``no_events``/``no_jump`` for a
system without events.

Caching (numba 0.68; ``tests/test_integrator.py::test_kernel_cache_is_reused_by_a_new_process``
checks it):
a ``@njit(cache=True)`` function that receives other jitted functions as arguments is typed on
the *dispatcher objects* themselves, so every new process misses the cache, recompiles and
appends one more ``.nbc`` file to the index (it grows without bound). This kernel therefore
declares its function arguments as first-class function types (``RHS_TYPE``, ``EVENTS_TYPE``,
``JUMP_TYPE``) in an explicit signature: it is compiled once for *all* systems (once per method:
``kernel(method_code)``, each holding one method's code, :func:`_make_integrate`), the on-disk
cache is reused by every later process (on the 2-core dev machine about 5 s to compile the
Dormand-Prince kernel once, then 0.5-1.6 s to load, depending on the machine's load), and a
system's functions are called through a function pointer (in a micro-benchmark as fast as a
direct, specialized call). A kernel is built lazily on the first call of ``kernel()``, so
importing this module stays cheap. Passing a dispatcher costs
~0.25 ms per call (numba resolves its address each time): fine for long integrations, worth
batching for many very short ones. ``kernel()`` can also be called from other jitted code.
Editing a system's functions never makes the kernel recompile: they are compiled and cached for
the fixed signature by their own dispatchers, whose caches notice the edit.

Events: a crossing of event k between two accepted steps (respecting ``directions[k]``: +1 only
from g < 0 to g >= 0, -1 the reverse, 0 both; a zero at the step start counts as scipy does) is
located on the dense output by Brent's method (scipy's brentq, xtol = rtol = 4 eps) and reported on
the side of the zero where g still has its pre-crossing sign (so a ball located at an impact is
never below the floor). Only the earliest event of a step is handled; the step is cut there, the
state is logged (before ``jump`` modifies it), ``jump`` is called, f is recomputed in the new mode
and the next step starts from the event. An event cannot fire again within
``REFIRE_WINDOW * (|t| + |h|)`` of its previous firing: that suppresses the spurious second zero at
the restart point (the located time is only known to a few ulp). A truly Zeno sequence (bounces
closer than that) is the model's job: switch to a resting mode in ``jump``.

Outputs at ``t_eval`` (sorted, ``t_eval[0] >= t0``; the integration ends at ``t_eval[-1]``): by
default the dense output is evaluated (the step end itself is copied, not interpolated); with
``land_on_eval=True`` every step that would pass the next output time is clipped to end exactly on
it (stroboscopic sampling), and after an accepted clipped step the controller keeps the larger of
its own proposal and the unclipped step it had proposed, so sampling does not shrink the steps.
An output time equal to an event time gets the state before the jump. ``mode_out`` holds the mode
of the step each output came from.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit, types

from pendulab.integrator import tableaus as tab

COMPLETED = 0
"""Status: ``t_eval[-1]`` reached. Positive statuses are terminal-event codes from ``jump``."""
DIVERGED = -1
"""Status: a non-finite value in y or f that smaller steps could not avoid."""
MAX_STEPS = -2
"""Status: ``max_steps`` accepted steps taken before the end."""
STEP_TOO_SMALL = -3
"""Status: the step fell below 10 ulp of t (scipy's criterion), e.g. at a singularity."""

STATUS_MESSAGES = {
    COMPLETED: "completed",
    DIVERGED: "diverged (non-finite state or derivative)",
    MAX_STEPS: "maximum number of steps reached",
    STEP_TOO_SMALL: "required step size is less than spacing between numbers",
}

DOPRI5 = 0
DOP853 = 1
METHODS = {"dopri5": DOPRI5, "RK45": DOPRI5, "dop853": DOP853, "DOP853": DOP853}
"""Method name -> ``method_code``; scipy's spellings are accepted as aliases."""

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
REFIRE_WINDOW = 1e-12
"""Relative time window in which an event that just fired is not detected again."""
_EPS = np.finfo(np.float64).eps
_ROOT_TOL = 4 * _EPS  # scipy's handle_events: brentq(xtol=4 * EPS, rtol=4 * EPS)
_ROOT_MAXITER = 100


_f8 = types.float64
_i8 = types.int64
_vec = types.float64[::1]
RHS_TYPE = types.FunctionType(types.none(_f8, _vec, _vec, _i8, _vec))
"""First-class type of ``rhs(t, y, p, mode, dydt)``."""
EVENTS_TYPE = types.FunctionType(types.none(_f8, _vec, _vec, _i8, _vec))
"""First-class type of ``events(t, y, p, mode, g)``."""
JUMP_TYPE = types.FunctionType(types.int64(_f8, _vec, _vec, _i8, _i8))
"""First-class type of ``jump(t, y, p, mode, k) -> new mode or -status``."""
KERNEL_SIGNATURE = (
    RHS_TYPE,  # rhs
    EVENTS_TYPE,  # events
    JUMP_TYPE,  # jump
    _i8,  # n_events
    types.int64[::1],  # directions
    _f8,  # t0
    _vec,  # y0
    _i8,  # mode0
    _vec,  # p
    _vec,  # t_eval
    _f8,  # rtol
    _vec,  # atol: length 1 (scalar) or n
    _f8,  # first_step (<= 0: automatic)
    _f8,  # max_step (<= 0 or inf: unbounded)
    _i8,  # max_steps (accepted steps)
    types.boolean,  # land_on_eval
    _i8,  # event_capacity
)


@njit(cache=True, error_model="numpy")
def no_events(t: float, y: np.ndarray, p: np.ndarray, mode: int, g: np.ndarray) -> None:
    """Events function of a system without events (``n_events = 0``; never called)."""
    return None


@njit(cache=True, error_model="numpy")
def no_jump(t: float, y: np.ndarray, p: np.ndarray, mode: int, k: int) -> int:
    """Jump function that keeps the mode and the state."""
    return mode


@njit(cache=True, error_model="numpy")
def _copy(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst[:] = src`` (equal sizes) as a loop: the same values, without numba's
    slice-assignment shape check, whose error message alone (string formatting) took ~3 s of
    the kernel's compile (``benchmarks/compile_profile.py``)."""
    for i in range(src.size):
        dst[i] = src[i]


@njit(cache=True, error_model="numpy")
def _all_finite(x: np.ndarray) -> bool:
    for v in x:
        if not np.isfinite(v):
            return False
    return True


@njit(cache=True, error_model="numpy")
def _atol_at(atol: np.ndarray, j: int) -> float:
    return atol[0] if atol.size == 1 else atol[j]


@njit(cache=True, error_model="numpy")
def _select_initial_step(rhs, t0, y0, p, mode, f0, t_bound, max_step, order, rtol, atol, work):
    """scipy's ``select_initial_step`` (Hairer, Norsett, Wanner, Sec. II.4); one RHS call."""
    n = y0.size
    interval_length = abs(t_bound - t0)
    if interval_length == 0.0:
        return 0.0
    # scipy's norms (np.linalg.norm(x) / x.size ** 0.5) as loops, the same operations in the
    # same order: array expressions compile a loop each, ~0.5 s of a fresh cache's compile
    root_n = n**0.5
    scale = np.empty(n)
    s0 = 0.0
    s1 = 0.0
    for j in range(n):
        scale[j] = _atol_at(atol, j) + abs(y0[j]) * rtol
        a = y0[j] / scale[j]
        s0 += a * a
        b = f0[j] / scale[j]
        s1 += b * b
    d0 = np.sqrt(s0) / root_n
    d1 = np.sqrt(s1) / root_n
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = min(h0, interval_length)
    y1 = np.empty(n)
    for j in range(n):
        y1[j] = y0[j] + h0 * f0[j]
    rhs(t0 + h0, y1, p, mode, work)
    s2 = 0.0
    for j in range(n):
        c = (work[j] - f0[j]) / scale[j]
        s2 += c * c
    d2 = np.sqrt(s2) / root_n / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1 / (order + 1))
    return min(100 * h0, h1, interval_length, max_step)


@njit(cache=True, error_model="numpy")
def _stage_state(K, A, s, y, h, out):
    # out = y + (K[:s]^T A[s, :s]) * h, summed in stage order like np.dot; zero coefficients are
    # skipped, which also keeps a non-finite unused stage from poisoning the sum (0 * inf).
    # one component at a time, the sum in a register: the same additions in the same order as
    # accumulating whole rows into out, without storing and reloading out per stage
    n = y.size
    for j in range(n):
        acc = 0.0
        for m in range(s):
            a = A[s, m]
            if a != 0.0:
                acc += a * K[m, j]
        out[j] = y[j] + acc * h


# The Dormand-Prince 5(4) tableau as module globals: numba freezes global arrays into the
# compiled code, so LLVM unrolls the stage sums and drops the zero coefficients at compile
# time (the kernel's tableau is otherwise a run-time array, its zero tests run-time branches).
_D5_A = tab.DOPRI5_A
_D5_B = tab.DOPRI5_B
_D5_C = tab.DOPRI5_C
_D5_E = tab.DOPRI5_E


@njit(cache=True, error_model="numpy")
def _build_dense(rhs, p, mode, dop853, n_stages, A, C, Pd, K, t_old, h, y_old, y_new, work, F):
    """Fill F with the step's interpolation coefficients; returns the RHS calls it made.
    ``dop853`` None: Dormand-Prince 5(4)'s interpolant (DOP853's branch is pruned when numba
    compiles it, :func:`kernel`), else DOP853's."""
    n = y_old.size
    if dop853 is None:
        # Q = K^T P, stored transposed: F[i] is the coefficient of x^(i+1).
        for i in range(Pd.shape[1]):
            for j in range(n):
                F[i, j] = 0.0
            for m in range(n_stages + 1):
                c = Pd[m, i]
                if c != 0.0:
                    for j in range(n):
                        F[i, j] += K[m, j] * c
        return 0
    n_ext = A.shape[0]
    for s in range(n_stages + 1, n_ext):
        _stage_state(K, A, s, y_old, h, work)
        rhs(t_old + C[s] * h, work, p, mode, K[s])
    for j in range(n):
        delta_y = y_new[j] - y_old[j]
        F[0, j] = delta_y
        F[1, j] = h * K[0, j] - delta_y
        F[2, j] = 2 * delta_y - h * (K[n_stages, j] + K[0, j])
    for i in range(Pd.shape[0]):
        for j in range(n):
            F[3 + i, j] = 0.0
        for m in range(n_ext):
            c = Pd[i, m]
            if c != 0.0:
                for j in range(n):
                    F[3 + i, j] += c * K[m, j]
        for j in range(n):
            F[3 + i, j] *= h
    return n_ext - n_stages - 1


@njit(cache=True, error_model="numpy")
def _interpolate(dop853, F, n_coef, t_old, h, y_old, t, out):
    """Evaluate the dense output of the step [t_old, t_old + h] at t into out (``dop853`` as
    :func:`_build_dense`)."""
    n = y_old.size
    x = (t - t_old) / h
    if dop853 is None:
        for j in range(n):
            acc = 0.0
            pw = 1.0
            for i in range(n_coef):
                pw *= x  # cumprod, as in scipy
                acc += F[i, j] * pw
            out[j] = h * acc + y_old[j]
        return
    for j in range(n):
        acc = 0.0
        for i in range(n_coef):
            acc += F[n_coef - 1 - i, j]
            if i % 2 == 0:
                acc *= x
            else:
                acc *= 1 - x
        out[j] = acc + y_old[j]


@njit(cache=True, error_model="numpy")
def _crossing(g0: float, g1: float, direction: int) -> bool:
    # scipy's find_active_events, except that an identically zero g (no sign information) is
    # not a crossing.
    if g0 == 0.0 and g1 == 0.0:
        return False
    up = g0 <= 0.0 and g1 >= 0.0
    down = g0 >= 0.0 and g1 <= 0.0
    if direction > 0:
        return up
    if direction < 0:
        return down
    return up or down


@njit(cache=True, error_model="numpy")
def _event_value(events, p, mode, k, dop853, F, n_coef, t_old, h, y_old, t, y_tmp, g_tmp):
    _interpolate(dop853, F, n_coef, t_old, h, y_old, t, y_tmp)
    events(t, y_tmp, p, mode, g_tmp)
    return g_tmp[k]


@njit(cache=True, error_model="numpy")
def _locate(events, p, mode, k, dop853, F, n_coef, t_old, h, y_old, ga, tb, gb, y_tmp, g_tmp):
    """Zero of event k in [t_old, tb] (scipy's brentq), on the pre-crossing side of the zero."""
    xpre = t_old
    xcur = tb
    fpre = ga
    fcur = gb
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    for _ in range(_ROOT_MAXITER):
        if fpre != 0.0 and fcur != 0.0 and (np.signbit(fpre) != np.signbit(fcur)):
            xblk = xpre
            fblk = fpre
            spre = xcur - xpre
            scur = spre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = (_ROOT_TOL + _ROOT_TOL * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0.0 or abs(sbis) < delta:
            break
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur = _event_value(
            events, p, mode, k, dop853, F, n_coef, t_old, h, y_old, xcur, y_tmp, g_tmp
        )
    if fcur == 0.0 or np.signbit(fcur) == np.signbit(ga):
        return xcur
    return xblk


def _make_integrate(dop853):
    """The integrator kernel's Python function for one method: ``dop853`` None for
    Dormand-Prince 5(4), 1 for DOP853. numba sees ``dop853`` as a constant of the closure and
    prunes the other method's branches before typing them (here, and in the helpers it is
    handed to as an argument), so each kernel compiles one method's code (:func:`kernel`)."""

    def _integrate_impl(
        rhs,
        events,
        jump,
        n_events,
        directions,
        t0,
        y0,
        mode0,
        p,
        t_eval,
        rtol,
        atol,
        first_step,
        max_step,
        max_steps,
        land_on_eval,
        event_capacity,
    ):
        n = y0.size
        n_eval = t_eval.size
        # the method's tableau: global arrays, frozen into the compiled code
        if dop853 is None:
            n_stages, error_order = tab.DOPRI5_N_STAGES, tab.DOPRI5_ERROR_ORDER
            A, B, C, E, E_aux, Pd = _D5_A, _D5_B, _D5_C, _D5_E, _D5_E, tab.DOPRI5_P
            n_coef = Pd.shape[1]
        else:
            n_stages, error_order = tab.DOP853_N_STAGES, tab.DOP853_ERROR_ORDER
            A, B, C, E, E_aux, Pd = (tab.DOP853_A, tab.DOP853_B, tab.DOP853_C, tab.DOP853_E5,
                                     tab.DOP853_E3, tab.DOP853_D)
            n_coef = Pd.shape[0] + 3
        n_ext = A.shape[0]
        error_exponent = -1.0 / (error_order + 1)
        root_n = n**0.5
        atol_scalar = atol.size == 1
        atol_0 = atol[0]
        if not max_step > 0.0:
            max_step = np.inf

        y_out = np.full((n_eval, n), np.nan)
        mode_out = np.full(n_eval, -1, dtype=np.int64)
        cap = max(event_capacity, 0)
        ev_t = np.full(cap, np.nan)
        ev_k = np.full(cap, -1, dtype=np.int64)
        ev_y = np.full((cap, n), np.nan)
        n_ev = 0
        n_rhs = 0
        n_accepted = 0
        n_rejected = 0

        # stage rows; K[0] is always f(t, y) of the current state. At least 7 rows, so that the
        # Dormand-Prince stages' rows exist as views made once: a view made at each call (K[s])
        # counts a reference to K with two atomic instructions per stage
        K = np.empty((max(n_ext, 7), n))
        K1, K2, K3, K4, K5, K6 = K[1], K[2], K[3], K[4], K[5], K[6]
        y = y0.copy()
        y_new = np.empty(n)
        y_seg = np.empty(n)
        work = np.empty(n)
        F = np.empty((n_coef, n))
        # 1.0, not garbage, in any slot an events function leaves unwritten: it then never fires
        # (a smooth-path events function that wrote 4 of 6 slots made runs non-deterministic)
        g_old = np.ones(n_events)
        g_new = np.ones(n_events)
        g_tmp = np.ones(n_events)
        fired = np.zeros(n_events, dtype=np.bool_)
        last_fire = np.zeros(n_events)

        t = t0
        mode = mode0
        h_abs = 0.0
        t_bound = t_eval[n_eval - 1] if n_eval > 0 else t0
        i_out = 0
        while i_out < n_eval and t_eval[i_out] <= t:
            _copy(y_out[i_out], y)
            mode_out[i_out] = mode
            i_out += 1

        status = COMPLETED
        if not _all_finite(y):
            status = DIVERGED
        elif t < t_bound:
            rhs(t, y, p, mode, K[0])
            n_rhs += 1
            if not _all_finite(K[0]):
                status = DIVERGED
            elif first_step > 0.0:
                h_abs = first_step
            else:
                h_abs = _select_initial_step(
                    rhs, t, y, p, mode, K[0], t_bound, max_step, error_order, rtol, atol, work
                )
                n_rhs += 1
            if n_events > 0:
                events(t, y, p, mode, g_old)

        while status == COMPLETED and t < t_bound:
            if n_accepted >= max_steps:
                status = MAX_STEPS
                break
            t_target = t_eval[i_out] if land_on_eval else t_bound

            # One step, scipy's RungeKutta._step_impl.
            min_step = 10 * abs(np.nextafter(t, np.inf) - t)
            if h_abs > max_step:
                h_abs = max_step
            elif h_abs < min_step:
                h_abs = min_step
            step_rejected = False
            saw_nonfinite = False
            while True:
                if h_abs < min_step:
                    status = DIVERGED if saw_nonfinite else STEP_TOO_SMALL
                    break
                h_proposed = h_abs
                t_new = t + h_abs
                clipped = t_new > t_target
                if clipped:
                    t_new = t_target
                h = t_new - t
                h_abs = abs(h)

                if dop853 is None:
                    # Dormand-Prince 5(4) on its constant tableau, the generic loop's operations in
                    # its order (the same bits); written out here, as the error norm and the copies
                    # below: a call, even one numba inlines, counts references to its array
                    # arguments with atomic instructions at every step
                    for s in range(1, 6):
                        for j in range(n):
                            acc = 0.0
                            for m in range(s):
                                if _D5_A[s, m] != 0.0:
                                    acc += _D5_A[s, m] * K[m, j]
                            work[j] = y[j] + acc * h
                        t_s = t + _D5_C[s] * h
                        if s == 1:
                            rhs(t_s, work, p, mode, K1)
                        elif s == 2:
                            rhs(t_s, work, p, mode, K2)
                        elif s == 3:
                            rhs(t_s, work, p, mode, K3)
                        elif s == 4:
                            rhs(t_s, work, p, mode, K4)
                        else:
                            rhs(t_s, work, p, mode, K5)
                    for j in range(n):
                        acc = 0.0
                        for m in range(6):
                            if _D5_B[m] != 0.0:
                                acc += K[m, j] * _D5_B[m]
                        y_new[j] = y[j] + h * acc
                    # t_new, not t + h: they differ in the last bit
                    rhs(t_new, y_new, p, mode, K6)
                else:
                    for s in range(1, n_stages):
                        _stage_state(K, A, s, y, h, work)
                        rhs(t + C[s] * h, work, p, mode, K[s])
                    for j in range(n):
                        acc = 0.0
                        for m in range(n_stages):
                            if B[m] != 0.0:
                                acc += K[m, j] * B[m]
                        y_new[j] = y[j] + h * acc
                    rhs(t_new, y_new, p, mode, K[n_stages])
                n_rhs += n_stages

                finite = True
                for j in range(n):
                    if not (np.isfinite(y_new[j]) and np.isfinite(K[n_stages, j])):
                        finite = False
                error_norm = np.inf
                if finite:
                    if dop853 is None:  # Dormand-Prince 5(4)'s plain estimate
                        s2 = 0.0
                        for j in range(n):
                            a_j = atol_0 if atol_scalar else atol[j]
                            scale = a_j + max(abs(y[j]), abs(y_new[j])) * rtol
                            e = 0.0
                            for m in range(7):
                                if _D5_E[m] != 0.0:
                                    e += K[m, j] * _D5_E[m]
                            e = e * h / scale
                            s2 += e * e
                        error_norm = np.sqrt(s2) / root_n  # root_n once per run: no pow per step
                    else:
                        e5_2 = 0.0
                        e3_2 = 0.0
                        for j in range(n):
                            scale = _atol_at(atol, j) + max(abs(y[j]), abs(y_new[j])) * rtol
                            e5 = 0.0
                            e3 = 0.0
                            for m in range(n_stages + 1):
                                if E[m] != 0.0:
                                    e5 += K[m, j] * E[m]
                                if E_aux[m] != 0.0:
                                    e3 += K[m, j] * E_aux[m]
                            e5 /= scale
                            e3 /= scale
                            e5_2 += e5 * e5
                            e3_2 += e3 * e3
                        # scipy squares np.linalg.norm(...): the round trip through sqrt matters
                        # for reproducing its step sizes to the last bit.
                        e5_2 = np.sqrt(e5_2) ** 2
                        e3_2 = np.sqrt(e3_2) ** 2
                        if e5_2 == 0.0 and e3_2 == 0.0:
                            error_norm = 0.0
                        else:
                            denom = e5_2 + 0.01 * e3_2
                            error_norm = abs(h) * e5_2 / np.sqrt(denom * n)
                    finite = np.isfinite(error_norm)

                if finite and error_norm < 1.0:
                    if error_norm == 0.0:
                        factor = MAX_FACTOR
                    else:
                        factor = min(MAX_FACTOR, SAFETY * error_norm**error_exponent)
                    if step_rejected:
                        factor = min(1.0, factor)
                    h_abs *= factor
                    # Clipping to an output time says nothing about the error of a full step.
                    if clipped and not step_rejected:
                        h_abs = max(h_abs, h_proposed)
                    break
                if finite:
                    h_abs *= max(MIN_FACTOR, SAFETY * error_norm**error_exponent)
                else:
                    # scipy's max(MIN_FACTOR, nan) is MIN_FACTOR: retry smaller, else DIVERGED.
                    saw_nonfinite = True
                    h_abs *= MIN_FACTOR
                step_rejected = True
                n_rejected += 1
            if status != COMPLETED:
                break
            n_accepted += 1

            # Events of the accepted step [t, t_new]: only the earliest is handled.
            dense_ready = False
            event_k = -1
            t_seg = t_new
            if n_events > 0:
                events(t_new, y_new, p, mode, g_new)
                for k in range(n_events):
                    if not _crossing(g_old[k], g_new[k], directions[k]):
                        continue
                    if not dense_ready:
                        n_rhs += _build_dense(
                            rhs, p, mode, dop853, n_stages, A, C, Pd, K, t, h, y, y_new, work, F
                        )
                        dense_ready = True
                    t_root = _locate(
                        events,
                        p,
                        mode,
                        k,
                        dop853,
                        F,
                        n_coef,
                        t,
                        h,
                        y,
                        g_old[k],
                        t_new,
                        g_new[k],
                        work,
                        g_tmp,
                    )
                    window = REFIRE_WINDOW * (abs(last_fire[k]) + h)
                    if fired[k] and t_root - last_fire[k] <= window:
                        continue
                    if event_k < 0 or t_root < t_seg:
                        event_k = k
                        t_seg = t_root
            if event_k < 0 or t_seg == t_new:
                for j in range(n):
                    y_seg[j] = y_new[j]
            elif t_seg == t:
                _copy(y_seg, y)
            else:
                _interpolate(dop853, F, n_coef, t, h, y, t_seg, y_seg)

            while i_out < n_eval and t_eval[i_out] <= t_seg:
                if t_eval[i_out] == t_seg:
                    _copy(y_out[i_out], y_seg)
                else:
                    if not dense_ready:
                        n_rhs += _build_dense(
                            rhs, p, mode, dop853, n_stages, A, C, Pd, K, t, h, y, y_new, work, F
                        )
                        dense_ready = True
                    _interpolate(dop853, F, n_coef, t, h, y, t_eval[i_out], y_out[i_out])
                mode_out[i_out] = mode
                i_out += 1

            if event_k < 0:
                t = t_new
                for j in range(n):
                    y[j] = y_new[j]
                    K[0, j] = K[n_stages, j]
                for k in range(n_events):
                    g_old[k] = g_new[k]
                continue

            if n_ev < cap:
                ev_t[n_ev] = t_seg
                ev_k[n_ev] = event_k
                _copy(ev_y[n_ev], y_seg)
            n_ev += 1
            t = t_seg
            _copy(y, y_seg)
            fired[event_k] = True
            last_fire[event_k] = t_seg
            new_mode = jump(t, y, p, mode, event_k)
            if new_mode < 0:
                status = -new_mode
                break
            mode = new_mode
            rhs(t, y, p, mode, K[0])
            n_rhs += 1
            if not (_all_finite(y) and _all_finite(K[0])):
                status = DIVERGED
                break
            events(t, y, p, mode, g_old)

        return (
            y_out,
            mode_out,
            i_out,
            status,
            t,
            y,
            mode,
            ev_t,
            ev_k,
            ev_y,
            n_ev,
            n_rhs,
            n_accepted,
            n_rejected,
        )

    return _integrate_impl


_integrate_impl = _make_integrate(None)
"""The Dormand-Prince 5(4) kernel's Python function (what a first run compiles)."""
_integrate_dop853_impl = _make_integrate(1)
"""The DOP853 kernel's."""
_KERNELS: dict[int, Any] = {}


def kernel(method_code: int = DOPRI5) -> Any:
    """The compiled kernel of one method (a numba dispatcher with ``KERNEL_SIGNATURE``; a
    ``METHODS`` code, default Dormand-Prince 5(4)), built on first use.

    One kernel per method, each holding that method's code only (:func:`_make_integrate`): a
    run compiles (or loads) the one it uses, and a fresh clone's first run, Dormand-Prince
    5(4), does not compile DOP853's stages, error estimate and interpolant (about a quarter of
    the kernel's compile time). Called from Python by :func:`solve` (any system, and through it
    :func:`pendulab.integrator.rig.integrate_rig`, the rig), and directly from other jitted
    code (the Lyapunov QR loop).
    """
    if method_code not in _KERNELS:
        from .compile_notice import announce_compile

        impl = _integrate_impl if method_code == DOPRI5 else _integrate_dop853_impl
        announce_compile(impl)
        _KERNELS[method_code] = njit(KERNEL_SIGNATURE, cache=True, error_model="numpy")(impl)
    return _KERNELS[method_code]


@dataclass(frozen=True)
class IntegrationResult:
    """What ``solve`` returns; times in the units of ``t0``, states as ``y0``."""

    t: np.ndarray
    """Output times reached, ``t_eval[:n_out]``."""
    y: np.ndarray
    """States at ``t``, shape (n_out, n)."""
    mode: np.ndarray
    """Mode in effect at each output time."""
    status: int
    """``COMPLETED``, a terminal-event code (> 0), or a negative failure status."""
    t_final: float
    y_final: np.ndarray
    """State where the integration stopped (after the jump of a terminal event)."""
    mode_final: int
    event_t: np.ndarray
    """Logged event times, at most ``event_capacity``."""
    event_index: np.ndarray
    event_y: np.ndarray
    """Logged states at the events, before ``jump`` modified them."""
    n_events_located: int
    """Every located event, also those past ``event_capacity``."""
    n_rhs: int
    n_accepted: int
    n_rejected: int

    @property
    def success(self) -> bool:
        """True when the end time or a terminal event was reached."""
        return self.status >= 0

    @property
    def message(self) -> str:
        if self.status > 0:
            return f"terminal event (status {self.status})"
        return STATUS_MESSAGES[self.status]


def solve(
    rhs: Any,
    t0: float,
    y0: Any,
    t_eval: Any,
    p: Any = None,
    *,
    mode0: int = 0,
    events: Any = None,
    jump: Any = None,
    n_events: int = 0,
    directions: Any = None,
    method: str = "dopri5",
    rtol: float = 1e-3,
    atol: Any = 1e-6,
    first_step: float | None = None,
    max_step: float = np.inf,
    max_steps: int = 100_000_000,
    land_on_eval: bool = False,
    event_capacity: int = 1024,
) -> IntegrationResult:
    """Integrate ``rhs`` from ``t0`` to ``t_eval[-1]`` in compiled code (defaults of ``solve_ivp``).

    ``directions`` defaults to 0 (both) for every event; ``events``/``jump`` default to
    ``no_events``/``no_jump``. Raises ``ValueError`` on inputs a caller can get wrong.
    """
    y0a = np.array(y0, dtype=np.float64).ravel()
    n = y0a.size
    if n == 0:
        raise ValueError("y0 must not be empty")
    t_ev = np.array(t_eval, dtype=np.float64).ravel()
    if t_ev.size == 0:
        raise ValueError("t_eval must hold at least one time")
    if not np.all(np.isfinite(t_ev)) or np.any(np.diff(t_ev) < 0):
        raise ValueError("t_eval must be finite and sorted ascending")
    if t_ev[0] < t0:
        raise ValueError(f"t_eval[0] = {t_ev[0]} lies before t0 = {t0}")
    if method not in METHODS:
        raise ValueError(f"method {method!r} is not one of {sorted(METHODS)}")
    if not rtol > 0:
        raise ValueError(f"rtol must be positive, got {rtol}")
    # scipy raises rtol to 100 eps for the same reason: below it the error test cannot be met.
    rtol = max(float(rtol), 100 * _EPS)
    atol_a = np.array(atol, dtype=np.float64).ravel()
    if atol_a.size not in (1, n) or np.any(atol_a < 0):
        raise ValueError(f"atol must be >= 0, a scalar or of length {n}")
    if n_events < 0:
        raise ValueError("n_events must be >= 0")
    if directions is None:
        dirs = np.zeros(n_events, dtype=np.int64)
    else:
        dirs = np.array(directions, dtype=np.int64).ravel()
    if dirs.size != n_events:
        raise ValueError(f"directions has {dirs.size} entries for {n_events} events")
    if n_events > 0 and events is None:
        raise ValueError("n_events > 0 needs an events function")
    pa = np.zeros(0) if p is None else np.array(p, dtype=np.float64).ravel()
    (y_out, modes, n_out, status, t_final, y_final, mode_final, ev_t, ev_k, ev_y, n_ev, n_rhs,
     n_accepted, n_rejected) = kernel(METHODS[method])(
        rhs,
        no_events if events is None else events,
        no_jump if jump is None else jump,
        int(n_events),
        dirs,
        float(t0),
        y0a,
        int(mode0),
        pa,
        t_ev,
        rtol,
        atol_a,
        -1.0 if first_step is None else float(first_step),
        float(max_step),
        int(max_steps),
        bool(land_on_eval),
        int(event_capacity),
    )
    n_log = min(n_ev, ev_t.size)
    return IntegrationResult(
        t=t_ev[:n_out],
        y=y_out[:n_out],
        mode=modes[:n_out],
        status=int(status),
        t_final=float(t_final),
        y_final=y_final,
        mode_final=int(mode_final),
        event_t=ev_t[:n_log],
        event_index=ev_k[:n_log],
        event_y=ev_y[:n_log],
        n_events_located=int(n_ev),
        n_rhs=int(n_rhs),
        n_accepted=int(n_accepted),
        n_rejected=int(n_rejected),
    )
