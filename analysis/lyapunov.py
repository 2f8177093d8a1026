"""Lyapunov spectra by the QR (Benettin / Shimada-Nagashima) method.

Written against a small interface, like DynamicalSystems.jl's ``lyapunovspectrum``: a flow is a
right-hand side ``f(t, y)`` with its Jacobian ``jac(t, y)``, a map is ``g(x)`` with ``jac(x)``,
and anything else (the rig's compiled integrator) supplies ``advance(t, y, Q)`` that carries the
state and a tangent basis over one re-orthonormalisation interval. All three share one QR loop
(:func:`_qr_loop`) and one result builder (:func:`_build_result`).

Convention: exponents are in 1/s for flows (per iteration for maps), sorted descending. For a
forced (non-autonomous) system integrated without a phase state there is no structural zero
exponent; an autonomous flow has one along the trajectory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kaplan_yorke import kaplan_yorke_dimension

__all__ = [
    "LyapunovResult",
    "lyapunov_from_tangent_flow",
    "lyapunov_spectrum",
    "lyapunov_spectrum_map",
]

FloatArray = NDArray[np.float64]
#: ``advance(t, y, Q) -> (y_new, Phi_new)``: state and tangent vectors one interval later.
Advance = Callable[[float, FloatArray, FloatArray], tuple[ArrayLike, ArrayLike]]


@dataclass(frozen=True, eq=False)
class LyapunovResult:
    """A Lyapunov spectrum with its error estimate and convergence history.

    Attributes:
        exponents: the ``k`` exponents, sorted descending, 1/s (per iteration for maps).
        error: standard error of each exponent over ``n_blocks`` consecutive time blocks of the
            averaging window, 1/s. It is a statistical estimate (blocks are assumed independent),
            not a bound; the integration bias (rtol, regularisation) is not in it.
        sum: sum of the exponents, 1/s; it equals the time average of tr J (a cheap check).
        kaplan_yorke: Kaplan-Yorke dimension of ``exponents`` (dimensionless). Only meaningful
            when the full spectrum (``k = n``) was computed.
        times: elapsed averaging time after each re-orthonormalisation, s, shape ``(m,)``.
        running: running estimates at ``times``, 1/s, shape ``(m, k)``, columns in the order of
            ``exponents``.
        t_total: averaging time actually used (a whole number of ``dt``), s.
        dt: re-orthonormalisation interval, s (1 for maps).
        final_state: state at the end, shape ``(n,)``.
        final_basis: orthonormal tangent basis at the end, shape ``(n, k)``; pass it as ``q0``
            to continue a run.
    """

    exponents: FloatArray
    error: FloatArray
    sum: float
    kaplan_yorke: float
    times: FloatArray
    running: FloatArray
    t_total: float
    dt: float
    final_state: FloatArray
    final_basis: FloatArray


def _reorthonormalise(phi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """QR of the evolved tangent vectors: the new orthonormal basis and log |diag R|."""
    q, r = np.linalg.qr(phi)
    d = np.diagonal(r)
    # numpy's Householder QR may return negative diagonal entries; flipping the matching
    # columns of Q makes diag R > 0, so each column keeps following "its" direction.
    q = q * np.where(d < 0.0, -1.0, 1.0)
    return q, np.log(np.abs(d))


def _initial_basis(n_state: int, n_exponents: int, q0: ArrayLike | None, seed: int) -> FloatArray:
    if q0 is not None:
        q = np.asarray(q0, dtype=float)
        if q.shape != (n_state, n_exponents):
            raise ValueError(f"q0 has shape {q.shape}, expected {(n_state, n_exponents)}")
        return _reorthonormalise(q)[0]
    # A random basis rather than the identity: coordinate axes can lie in an invariant subspace
    # (e.g. z for Lorenz) and then miss the leading direction when k < n.
    rng = np.random.default_rng(seed)
    return _reorthonormalise(rng.standard_normal((n_state, n_exponents)))[0]


def _n_steps(duration: float, dt: float, name: str) -> int:
    if duration < 0.0:
        raise ValueError(f"{name} must be >= 0, got {duration}")
    return int(round(duration / dt))


def _qr_loop(
    advance: Advance,
    y0: FloatArray,
    q0: FloatArray,
    t0: float,
    dt: float,
    n_transient: int,
    n_steps: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The one QR loop: returns log |diag R| per interval, shape (n_steps, k), state, basis."""
    y = y0
    q = q0
    # During the transient the basis is still re-orthonormalised (otherwise it overflows and
    # collapses onto the leading direction) but nothing is accumulated.
    for i in range(n_transient):
        y, phi = advance(t0 + i * dt, y, q)
        q, _ = _reorthonormalise(np.asarray(phi, dtype=float))
    t_start = t0 + n_transient * dt
    logs = np.empty((n_steps, q.shape[1]))
    for i in range(n_steps):
        y, phi = advance(t_start + i * dt, y, q)
        q, logs[i] = _reorthonormalise(np.asarray(phi, dtype=float))
    return logs, np.asarray(y, dtype=float), q


def _build_result(
    logs: FloatArray, dt: float, n_blocks: int, y: FloatArray, q: FloatArray
) -> LyapunovResult:
    n_steps = logs.shape[0]
    t_total = n_steps * dt
    exponents = logs.sum(axis=0) / t_total
    times = dt * np.arange(1, n_steps + 1)
    running = np.cumsum(logs, axis=0) / times[:, None]
    n_blocks = min(n_blocks, n_steps)
    if n_blocks >= 2:
        blocks = np.array_split(logs, n_blocks, axis=0)
        rates = np.array([b.sum(axis=0) / (b.shape[0] * dt) for b in blocks])
        error = rates.std(axis=0, ddof=1) / np.sqrt(n_blocks)
    else:
        error = np.full_like(exponents, np.nan)
    # QR already yields nearly descending order; sorting makes it exact for finite windows,
    # carrying each exponent's error and history along.
    order = np.argsort(exponents)[::-1]
    exponents = exponents[order]
    return LyapunovResult(
        exponents=exponents,
        error=error[order],
        sum=float(np.sum(exponents)),
        kaplan_yorke=kaplan_yorke_dimension(exponents),
        times=times,
        running=running[:, order],
        t_total=float(t_total),
        dt=float(dt),
        final_state=y,
        final_basis=q[:, order],
    )


def lyapunov_from_tangent_flow(
    advance: Advance,
    y0: ArrayLike,
    n_state: int,
    n_exponents: int,
    t_total: float,
    dt: float,
    transient: float = 0.0,
    *,
    t0: float = 0.0,
    n_blocks: int = 10,
    q0: ArrayLike | None = None,
    seed: int = 0,
) -> LyapunovResult:
    """Lyapunov spectrum from a caller-supplied state + tangent integrator.

    Args:
        advance: ``advance(t, y, Q) -> (y_new, Phi_new)`` integrates the state ``y`` (shape
            ``(n_state,)``) and the tangent vectors ``Q`` (shape ``(n_state, n_exponents)``,
            orthonormal on entry) from ``t`` to ``t + dt`` through the variational equations
            ``Phi' = J(t, y) Phi``; this is where a compiled integrator plugs in.
        y0: initial state.
        n_state: state dimension ``n``.
        n_exponents: number ``k <= n`` of leading exponents.
        t_total: averaging time after the transient, s; rounded to a whole number of ``dt``.
        dt: re-orthonormalisation interval, s.
        transient: time evolved (state and basis) before averaging starts, s.
        t0: initial time, s.
        n_blocks: number of consecutive blocks for the error estimate.
        q0: initial tangent basis ``(n, k)``; default a seeded random orthonormal basis.
        seed: seed of that random basis.
    """
    if dt <= 0.0:
        raise ValueError(f"dt must be > 0, got {dt}")
    if not 1 <= n_exponents <= n_state:
        raise ValueError(f"n_exponents must be in [1, {n_state}], got {n_exponents}")
    y = np.asarray(y0, dtype=float).copy()
    if y.shape != (n_state,):
        raise ValueError(f"y0 has shape {y.shape}, expected ({n_state},)")
    n_steps = _n_steps(t_total, dt, "t_total")
    if n_steps < 1:
        raise ValueError(f"t_total = {t_total} is shorter than one interval dt = {dt}")
    q = _initial_basis(n_state, n_exponents, q0, seed)
    logs, y, q = _qr_loop(advance, y, q, t0, dt, _n_steps(transient, dt, "transient"), n_steps)
    return _build_result(logs, dt, n_blocks, y, q)


def lyapunov_spectrum(
    f: Callable[[float, FloatArray], ArrayLike],
    jac: Callable[[float, FloatArray], ArrayLike],
    y0: ArrayLike,
    t_total: float,
    dt: float = 0.1,
    transient: float = 0.0,
    n_exponents: int | None = None,
    rtol: float = 1e-9,
    atol: float | ArrayLike = 1e-9,
    method: str = "DOP853",
    t0: float = 0.0,
    n_blocks: int = 10,
    *,
    q0: ArrayLike | None = None,
    seed: int = 0,
) -> LyapunovResult:
    """Lyapunov spectrum of the flow ``y' = f(t, y)`` by the QR method on solve_ivp.

    Each interval ``dt`` is one ``solve_ivp`` call on the augmented system ``[y, vec(Phi)]``
    with ``Phi' = J(t, y) Phi``: the Jacobian is evaluated once per right-hand-side call and
    applied to all ``k`` tangent vectors by one matrix product. The first step of each call is
    taken from the previous call's step size, which spares solve_ivp's initial-step search.

    Args:
        f: right-hand side, ``f(t, y) -> dy/dt``, shape ``(n,)``.
        jac: Jacobian ``df/dy``, ``jac(t, y) -> (n, n)``, 1/s.
        y0: initial state, shape ``(n,)``.
        t_total: averaging time after the transient, s (rounded to a whole number of ``dt``).
        dt: re-orthonormalisation interval, s. Keep ``exp(lambda_1 dt)`` and
            ``exp(-lambda_n dt)`` far from overflow; for stiff spectra make it smaller.
        transient: time evolved (state and tangent basis) before averaging starts, s.
        n_exponents: number ``k`` of leading exponents, default all ``n``.
        rtol, atol: solve_ivp tolerances. ``atol`` may be an array over the state; the tangent
            components, O(1) after each re-orthonormalisation, then get its smallest entry.
            docs/physics.md: the rig's exponents need ``rtol <= 1e-9``.
        method: explicit solve_ivp method ("DOP853", "RK45", ...).
        t0: initial time, s (the phase of a forced system).
        n_blocks: number of consecutive blocks for the error estimate.
        q0, seed: initial tangent basis, see :func:`lyapunov_from_tangent_flow`.

    Returns:
        A :class:`LyapunovResult`; ``sum`` equals the time average of tr J to integration
        accuracy (exactly ``tr J`` for constant-trace systems such as Lorenz).
    """
    y_init = np.asarray(y0, dtype=float).copy()
    n = y_init.size
    k = n if n_exponents is None else int(n_exponents)
    atol_arr = np.asarray(atol, dtype=float)
    if atol_arr.ndim == 0:
        atol_aug: float | FloatArray = float(atol_arr)
    elif atol_arr.shape == (n,):
        atol_aug = np.concatenate([atol_arr, np.full(n * k, atol_arr.min())])
    else:
        raise ValueError(f"atol must be a scalar or have shape ({n},), got {atol_arr.shape}")

    def augmented(t: float, z: FloatArray) -> FloatArray:
        y = z[:n]
        out = np.empty_like(z)
        out[:n] = f(t, y)
        out[n:] = (np.asarray(jac(t, y)) @ z[n:].reshape(n, k)).ravel()
        return out

    # here, not at the top: the rig's compiled spectrum imports this module for its QR
    # helpers, and scipy.integrate was a fifth of its import time
    from scipy.integrate import solve_ivp

    step: list[float | None] = [None]

    def advance(t: float, y: FloatArray, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        sol = solve_ivp(
            augmented,
            (t, t + dt),
            np.concatenate([y, q.ravel()]),
            method=method,
            rtol=rtol,
            atol=atol_aug,
            first_step=step[0],
        )
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{t}, {t + dt}] s: {sol.message}")
        if sol.t.size > 2:
            # The last step is clipped to land on t + dt; the largest step of the interval is
            # the solver's own choice and a good first step for the next call.
            step[0] = float(min(np.max(np.diff(sol.t)), dt))
        z = sol.y[:, -1]
        return z[:n], z[n:].reshape(n, k)

    return lyapunov_from_tangent_flow(
        advance, y_init, n, k, t_total, dt, transient, t0=t0, n_blocks=n_blocks, q0=q0, seed=seed
    )


def lyapunov_spectrum_map(
    g: Callable[[FloatArray], ArrayLike],
    jac: Callable[[FloatArray], ArrayLike],
    x0: ArrayLike,
    n_iter: int,
    transient: int = 0,
    n_exponents: int | None = None,
    n_blocks: int = 10,
    *,
    q0: ArrayLike | None = None,
    seed: int = 0,
) -> LyapunovResult:
    """Lyapunov spectrum of the map ``x_{m+1} = g(x_m)`` with Jacobian ``jac(x) = dg/dx``.

    Exponents are per iteration (``dt = 1``, ``times`` count iterations). ``transient``
    iterations are discarded first; ``n_iter`` iterations are averaged.
    """
    x_init = np.asarray(x0, dtype=float).copy()
    n = x_init.size
    k = n if n_exponents is None else int(n_exponents)

    def advance(_t: float, x: FloatArray, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        # The tangent map is the Jacobian at the point being mapped, not at its image.
        return np.asarray(g(x), dtype=float), np.asarray(jac(x)) @ q

    return lyapunov_from_tangent_flow(
        advance,
        x_init,
        n,
        k,
        float(n_iter),
        1.0,
        float(transient),
        n_blocks=n_blocks,
        q0=q0,
        seed=seed,
    )
