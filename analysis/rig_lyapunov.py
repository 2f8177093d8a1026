"""The rig's Lyapunov spectrum through its variational equations, QR loop compiled with numba.

Method: Benettin / Shimada-Nagashima QR. The state and ``k`` tangent vectors (``Phi' = J Phi``,
``J`` from the generated derivatives, ``kernel.rhs_tangent``) are integrated over one
re-orthonormalisation interval ``dt`` (s) by the compiled Dormand-Prince kernel, then
``Phi = Q R`` and ``log |R_ii|`` accumulate. The loop is compiled and calls the compiled kernel
(``pendulab.integrator.dopri.kernel()``) itself: a Python-level call of the integrator costs
~0.25 ms, too much for the 60k intervals of one omega. Everything else goes through the rig's
one door: the equations, parameter vector and event senses come from
:func:`pendulab.integrator.rig.rig_equations` (the analysis path, as every analysis), the
status names from :func:`pendulab.integrator.rig.status_name`, the tolerance layout from
:data:`pendulab.integrator.rig.TANGENT_UNCONTROLLED`. The last augmented component integrates
``tr J``, so each interval also yields the exact integral of the phase-space contraction rate:
the sum of all 8 exponents must equal its time average (Liouville), checked by
:attr:`RigLyapunovResult.trace_average`.

Convention for the forced (non-autonomous) rig: the exponents are those of the 8-D state
[l1, l2, phi1, phi2, l1', l2', phi1', phi2'] without a phase variable, in 1/s, sorted
descending: there is no structural zero exponent (the forcing phase is not a state), so a
quasi-periodic torus shows one exponent near 0 and a periodic orbit none. Error estimate: the
standard error over ``n_blocks`` consecutive windows (block spread); the integration bias is
not in it, hence :func:`checked_spectrum`, which reruns at a tighter tolerance or a wider
friction regularisation and flags every exponent that moves by more than its error estimate.
Kaplan-Yorke dimension by :func:`.kaplan_yorke.kaplan_yorke_dimension`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from pendulab.backend import initial_vector
from pendulab.errors import ScenarioError
from pendulab.integrator import dopri
from pendulab.integrator.rig import TANGENT_UNCONTROLLED, rig_equations, status_name
from pendulab.models import kernel as K

from .conventions import EXPONENT_CONVENTION
from .kaplan_yorke import kaplan_yorke_dimension
from .lyapunov import LyapunovResult, _build_result, _initial_basis

__all__ = [
    "EXPONENT_CONVENTION",
    "RigLyapunovResult",
    "CheckedSpectrum",
    "rig_spectrum",
    "checked_spectrum",
]


_KERN5 = None
"""The compiled integrator kernels (Dormand-Prince 5(4), DOP853: ``dopri.kernel``), each loaded
on the first spectrum of its method (not at import: 0.5-0.75 s from numba's cache). Set before
that method's QR loop (:data:`_QR_LOOPS`) is first compiled, which resolves it then."""
_KERN853 = None


def _load_kernel(method_code: int) -> None:
    global _KERN5, _KERN853
    if method_code == dopri.DOPRI5:
        if _KERN5 is None:
            _KERN5 = dopri.kernel(dopri.DOPRI5)
    elif _KERN853 is None:
        _KERN853 = dopri.kernel(dopri.DOP853)


def _make_qr_loop(dop853):
    """The QR loop calling the kernel of one method (``dop853`` None: Dormand-Prince 5(4), 1:
    DOP853): a constant of the closure, so numba prunes the other kernel's call and a loop
    compiles (and links) one kernel only, as :func:`pendulab.integrator.dopri._make_integrate`."""

    def _qr_loop(Y, p, dirs, t0, dt, n_transient, n_steps, k, rtol, atol, max_steps):
        """The compiled QR loop; returns (status, blocks done, logs, trace integrals, Y, t,
        n_rhs)."""
        logs = np.zeros((n_steps, k))
        traces = np.zeros(n_steps)
        t_eval = np.empty(1)
        t = t0
        n_rhs = 0
        first = 0.0
        status = 0
        n_total = n_transient + n_steps
        done = 0
        last = Y.size - 1
        for i in range(n_total):
            t_eval[0] = t0 + (i + 1) * dt
            Y[last] = 0.0
            # the smooth-law, bilateral-cable events: the analysis path (rig_equations)
            if dop853 is None:
                out = _KERN5(K.rhs_tangent, K.events_analysis, K.jump_bilateral, K.N_EVENTS,
                             dirs, t, Y, 0, p, t_eval, rtol, atol, first, np.inf, max_steps,
                             False, 1)
            else:
                out = _KERN853(K.rhs_tangent, K.events_analysis, K.jump_bilateral, K.N_EVENTS,
                               dirs, t, Y, 0, p, t_eval, rtol, atol, first, np.inf, max_steps,
                               False, 1)
            status = out[3]
            n_rhs += out[11]
            if status != 0:
                break
            Y = out[5]
            t = t_eval[0]
            # The mean accepted step of this interval is a good first step for the next one and
            # spares the kernel's initial-step search (one RHS call and often a too-small step).
            first = dt / max(out[12], 1)
            phi = np.empty((8, k))
            for a in range(8):
                for c in range(k):
                    phi[a, c] = Y[8 + a * k + c]
            q, r = np.linalg.qr(phi)
            for c in range(k):
                d = r[c, c]
                sgn = -1.0 if d < 0.0 else 1.0
                for a in range(8):
                    Y[8 + a * k + c] = q[a, c] * sgn
                if i >= n_transient:
                    logs[i - n_transient, c] = math.log(abs(d))
            if i >= n_transient:
                traces[i - n_transient] = Y[last]
                done += 1
        return status, done, logs, traces, Y, t, n_rhs

    return _qr_loop


_QR_LOOPS = {dopri.DOPRI5: njit(cache=True, error_model="numpy")(_make_qr_loop(None)),
             dopri.DOP853: njit(cache=True, error_model="numpy")(_make_qr_loop(1))}
"""The compiled QR loop per method code."""


@dataclass(frozen=True, eq=False)
class RigLyapunovResult:
    """A rig spectrum with the Liouville check and the settings that made it.

    ``spectrum`` is the generic :class:`.lyapunov.LyapunovResult` (exponents 1/s, block-spread
    error, Kaplan-Yorke dimension, running estimates). ``trace_average`` is the time average of
    tr J over the same window (1/s): it equals ``spectrum.sum`` when all 8 exponents are
    computed. ``status`` is "completed" or why the orbit ended (an l1 bound: no exponents).
    """

    spectrum: LyapunovResult | None
    trace_average: float
    status: str
    t_start: float
    t_total: float
    rtol: float
    atol: float
    eps: float
    n_rhs: int
    wall_s: float
    convention: str = EXPONENT_CONVENTION

    @property
    def exponents(self) -> np.ndarray:
        if self.spectrum is None:
            return np.full(0, np.nan)
        return self.spectrum.exponents

    @property
    def error(self) -> np.ndarray:
        if self.spectrum is None:
            return np.full(0, np.nan)
        return self.spectrum.error


def rig_spectrum(
    scenario,
    *,
    y0=None,
    t0: float = 0.0,
    t_total: float,
    dt: float | None = None,
    transient: float | None = None,
    n_exponents: int | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    n_blocks: int = 10,
    seed: int = 0,
    method: str = "dopri5",
    control_tangent: bool | None = None,
) -> RigLyapunovResult:
    """Leading ``n_exponents`` (default ``lyapunov.n_exponents``) of the rig from ``(t0, y0)``.

    ``transient`` (s, default ``lyapunov.transient``) evolves state and basis before averaging
    over ``t_total`` (s); ``dt`` (s), ``rtol``, ``atol`` default to the scenario's ``lyapunov``
    block. docs/physics.md: exponents need ``rtol <= 1e-9`` with tanh(v / 1e-4) friction.
    """
    eq = rig_equations(scenario, analysis=True, tangents=1)  # refuses what has no Jacobian
    if scenario.rig.connection != "spring":
        raise ScenarioError(f"scenario key 'rig.connection' = {scenario.rig.connection!r}: the "
                         "8-D spectrum is defined for the spring link only (the reduced "
                         "connections freeze coordinates, giving spurious zero exponents)")
    ly = scenario.lyapunov
    dt = float(ly.dt if dt is None else dt)
    transient = float(ly.transient if transient is None else transient)
    k = int(ly.n_exponents if n_exponents is None else n_exponents)
    rtol = float(ly.rtol if rtol is None else rtol)
    atol = float(ly.atol if atol is None else atol)
    if not 1 <= k <= 8:
        raise ScenarioError(f"scenario key 'lyapunov.n_exponents' = {k}: must be in 1..8")
    n_steps = int(round(t_total / dt))
    n_tr = int(round(transient / dt))
    if n_steps < 1:
        raise ScenarioError(f"scenario key 'lyapunov.dt' = {dt}: longer than the averaging "
                            f"window t_total = {t_total} s")
    y = initial_vector(scenario, None) if y0 is None else np.asarray(y0, float).ravel()[:8]
    Y = np.zeros(K.tangent_size(k))
    Y[:8] = y
    Y[8:8 + 8 * k] = _initial_basis(8, k, None, seed).ravel()
    start = time.perf_counter()
    # The tr J integral takes no part in the step control: it is a diagnostic and would
    # otherwise cost ~15 % more steps; state and tangents are controlled.
    atol_vec = np.full(Y.size, atol)
    atol_vec[-1] = TANGENT_UNCONTROLLED
    if control_tangent is None:
        control_tangent = k == 8  # the full spectrum: its sum must match mean tr J exactly
    if not control_tangent:
        # Step control on the state only, as DynamicalSystems.jl's tangent integrators do: the
        # tangent vectors follow the state's steps. Measured at omega = 8.168 / 8.5 / 8.908 over
        # 600 s at rtol 1e-9: 30-40 % fewer evaluations, lambda1 within its error estimate of
        # the fully controlled run; the sum of all 8 exponents then matches mean tr J only to
        # ~2e-4, so the full spectrum keeps the tangents under control.
        atol_vec[8:8 + 8 * k] = TANGENT_UNCONTROLLED
    method_code = dopri.METHODS[method]
    _load_kernel(method_code)
    try:
        status, done, logs, traces, Yf, t_end, n_rhs = _QR_LOOPS[method_code](
            Y, eq.p, eq.directions, float(t0), dt, n_tr, n_steps, k,
            max(rtol, 100 * np.finfo(float).eps), atol_vec, scenario.simulation.max_steps)
        status_text = status_name(int(status))
    except ZeroDivisionError:
        # Seen once in a 250-omega sweep (omega = 7.98): compiled code raises on x / 0.0 where
        # C would give inf, here inside the kernel's event root finder when the orbit meets
        # an l1 bound (the secant step of Brent's method with equal end values). The orbit
        # reached a bound either way: report no exponents rather than lose the sweep.
        status, done, logs, traces, Yf, n_rhs = -4, 0, None, None, Y, 0
        status_text = "failed: division by zero in the kernel (l1 bound event)"
    wall = time.perf_counter() - start
    spectrum = None
    trace_avg = math.nan
    if status == 0 and done == n_steps:
        q = Yf[8:8 + 8 * k].reshape(8, k).copy()
        spectrum = _build_result(logs, dt, n_blocks, Yf[:8].copy(), q)
        trace_avg = float(np.sum(traces) / (n_steps * dt))
    return RigLyapunovResult(spectrum, trace_avg, status_text, float(t0) + n_tr * dt,
                             n_steps * dt, rtol, atol, float(scenario.friction.eps), int(n_rhs),
                             wall)


@dataclass(frozen=True, eq=False)
class CheckedSpectrum:
    """A spectrum with its convergence check.

    ``base`` is the reported run, ``checks`` the reruns (tighter tolerance, wider
    regularisation...) keyed by what was changed. ``delta`` is the largest change of each
    exponent over the checks (1/s); ``flagged[i]`` is True when exponent i moved by more than
    ``flag_sigma`` times the combined block-spread error of the two runs.
    """

    base: RigLyapunovResult
    checks: dict[str, RigLyapunovResult] = field(default_factory=dict)
    delta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    flagged: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    flag_sigma: float = 1.0

    @property
    def converged(self) -> bool:
        return bool(self.base.spectrum is not None and not np.any(self.flagged))

    @property
    def kaplan_yorke(self) -> float:
        ex = self.base.exponents
        return kaplan_yorke_dimension(ex) if ex.size == 8 else math.nan


def checked_spectrum(
    scenario,
    *,
    checks: tuple[str, ...] = ("tolerance",),
    tighter: float = 0.1,
    wider: float = 10.0,
    flag_sigma: float = 1.0,
    **kwargs,
) -> CheckedSpectrum:
    """:func:`rig_spectrum` plus reruns that must not move the exponents.

    ``checks``: "tolerance" (rtol and atol times ``tighter``), "regularization"
    (``friction.eps`` times ``wider``). Every rerun starts from the same state and basis, so
    on a periodic orbit or a torus the difference is the integration / regularisation bias; on a
    chaotic orbit the orbits part after a few e-foldings and the difference is also statistical,
    which the combined error accounts for.
    """
    base = rig_spectrum(scenario, **kwargs)
    out: dict[str, RigLyapunovResult] = {}
    rtol = float(kwargs.pop("rtol", None) or scenario.lyapunov.rtol)
    atol = float(kwargs.pop("atol", None) or scenario.lyapunov.atol)
    for name in checks:
        if name == "tolerance":
            out[name] = rig_spectrum(scenario, rtol=rtol * tighter, atol=atol * tighter,
                                     **kwargs)
        elif name == "regularization":
            wide = scenario.replace(**{"friction.eps": scenario.friction.eps * wider})
            out[name] = rig_spectrum(wide, rtol=rtol, atol=atol, **kwargs)
        else:
            raise ValueError(f"unknown convergence check {name!r} (tolerance, regularization)")
    return compare_spectra(base, out, flag_sigma)


def compare_spectra(base, checks: dict, flag_sigma: float) -> CheckedSpectrum:
    """A :class:`CheckedSpectrum` from a base run and its reruns: an exponent is flagged when
    it moved by more than ``flag_sigma`` combined block-spread errors (or a run has none)."""
    k = base.exponents.size
    delta = np.zeros(k)
    flagged = np.zeros(k, dtype=bool) if base.spectrum is not None else np.ones(max(k, 1), bool)
    for res in checks.values():
        if res.spectrum is None or base.spectrum is None:
            flagged[:] = True
            continue
        d = np.abs(res.exponents - base.exponents)
        delta = np.maximum(delta, d)
        flagged |= d > flag_sigma * np.hypot(base.error, res.error)
    return CheckedSpectrum(base, checks, delta, flagged, flag_sigma)
