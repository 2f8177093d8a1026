"""One system interface for every analysis: the forced rig as a stroboscopic map and a flow on
any registered backend, in the spirit of DynamicalSystems.jl's ``DynamicalSystem``.

A :class:`RigSystem` holds a scenario, a current state (the 8-vector [l1, l2, phi1, phi2,
l1', l2', phi1', phi2'], m, rad, m/s, rad/s) and a current time t (s). What an analysis asks:

* ``step(n)``: advance n forcing periods T = 2 pi / omega (the stroboscopic map P^n);
* ``orbit(periods, record_from)``: the stroboscopic samples y(t + n T) of one run (orbit
  diagrams), ``trajectory(t_eval)``: the flow on a time grid (phase planes),
  ``section(plane, ...)``: crossings of a Poincare hyperplane;
* ``reinit(state, t)``, ``set_parameter(key, value)``, ``state``, ``time``, ``period``,
  ``status`` (why the last run ended: "completed" or an l1 bound, "diverged", ...);
* ``spectrum(...)``: Lyapunov exponents from the system's tangents.

Everything that integrates starts at the current (t, state) and leaves the system at the last
sample it reached, so ``step(2)`` and ``step(1); step(1)`` follow the same orbit (the forcing
phase omega t + theta is carried by t).

Two implementations, chosen by :func:`system_for`:

* :class:`ReferenceSystem`: the compiled integrator of the analyses
  (:func:`.stroboscopic.stroboscopic_map`, :func:`.stroboscopic.poincare_section`) with
  event-located crossings and exact tangents from the variational equations
  (:func:`.rig_lyapunov.checked_spectrum`);
* :class:`EngineSystem`: any other backend through ``pendulab.simulate(t_eval=...,
  initial_state=...)``, which starts the engine at t_eval[0] from an 8-state with the forcing
  phase of that time. Crossings are the roots of a cubic spline through the sampled orbit;
  exponents come from the generic QR loop (:func:`.lyapunov.lyapunov_from_tangent_flow`) on the
  stroboscopic map with finite-difference tangents (:meth:`EngineSystem.tangent_step`).

Each engine run restarts the engine from the 8-state (its cable stretch, solver warm start
and constraint state are rebuilt from it), so an engine's P(P(y)) and P^2(y) agree to the
engine's own accuracy, not to round-off.
"""

from __future__ import annotations

import math
import time as _time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pendulab.backend import initial_vector

from .conventions import ENGINE_EXPONENT_CONVENTION
from .poincare import Hyperplane, section_crossings

__all__ = ["RigSystem", "ReferenceSystem", "EngineSystem", "FlowSamples", "system_for",
           "REFERENCE", "FD_NOISE"]

FloatArray = NDArray[np.float64]
REFERENCE = "reference"

#: Noise level of an engine's period map P (state units per unit of 1 + |y|): what a run
#: from y and one from y + dy do not share besides the smooth dependence on dy (round-off over
#: ~1e4 fixed steps, the stopping tolerances of the constraint and Newton solvers). A forward
#: difference errs by ~ h |P''| + noise / h, least at h ~ sqrt(noise), so
#: :meth:`EngineSystem.tangent_step` takes h = sqrt(noise) (1 + |y|). Measured on
#: fig09_bifurcation:quick (default options, one column of DP, h from 1e-4 to 1e-9): MuJoCo
#: is flat for h = 1e-7 ... 1e-6 and noisy from 1e-8 (noise ~ 1e-13); pymunk flat for
#: 1e-6 ... 1e-5, noisy from 1e-7 (~3e-11); Exudyn's implicit solver noisy below 1e-5
#: (~1e-9). The "fd_step" check of :meth:`EngineSystem.spectrum` reruns at a 10x larger h.
#: An engine not listed gets :data:`DEFAULT_FD_NOISE`.
FD_NOISE: dict[str, float] = {"mujoco": 1e-13, "pymunk": 3e-11, "exudyn": 1e-9}
DEFAULT_FD_NOISE = 1e-9


@dataclass(frozen=True)
class FlowSamples:
    """The flow sampled on a time grid.

    Attributes:
        t: sample times reached, s, shape (q,).
        y: states there (8-D, SI), shape (q, 8); q < len(t_eval) when a bound ended the run.
        status: "completed" or why the run ended.
    """

    t: FloatArray
    y: FloatArray
    status: str


def _forcing_period(scenario) -> float:
    from .forcing import forcing_period

    return forcing_period(scenario)


class RigSystem(ABC):
    """The rig of a scenario on one backend, with a current state and time (see the module
    docstring). Build one with :func:`system_for`."""

    backend: str

    def __init__(self, scenario, state: ArrayLike | None = None, t: float = 0.0):
        self._scenario = scenario
        self.status = "completed"
        self.reinit(state, t)

    # ----------------------------------------------------------------------------- state
    @property
    def scenario(self):
        """The frozen scenario the system runs (replaced by :meth:`set_parameter`)."""
        return self._scenario

    @property
    def state(self) -> FloatArray:
        """Current 8-state (a copy), SI units."""
        return self._state.copy()

    @property
    def time(self) -> float:
        """Current time, s."""
        return self._time

    @property
    def period(self) -> float:
        """Forcing period T = 2 pi / omega, s (raises ValueError for omega <= 0)."""
        return _forcing_period(self._scenario)

    def reinit(self, state: ArrayLike | None = None, t: float = 0.0) -> None:
        """Restart from ``state`` (default: the scenario's initial state) at time ``t`` (s)."""
        self._state = initial_vector(self._scenario, state)
        self._time = float(t)
        self.status = "completed"

    def set_parameter(self, key: str, value: Any) -> None:
        """Set one scenario key, e.g. ``set_parameter("excitation.omega", 8.3)``; the state
        and time stay (the scenario's own checks raise ScenarioError for a bad value)."""
        self._scenario = self._scenario.replace(**{key: value})

    def _moved_to(self, t: float, y: FloatArray, status: str) -> None:
        self._time, self._state, self.status = float(t), np.array(y[:8], float), status

    # ----------------------------------------------------------------------------- runs
    def step(self, n: int = 1) -> FloatArray:
        """Advance ``n`` forcing periods (the stroboscopic map P^n); returns the new state.

        On a run that meets a bound the system stays at the last whole period it reached and
        :attr:`status` says why."""
        if n < 1:
            raise ValueError(f"step: n = {n} must be >= 1")
        self.orbit(n, record_from=n - 1)
        return self.state

    @abstractmethod
    def orbit(self, periods: int, record_from: int = 0):
        """Stroboscopic samples y(t + n T), n = record_from + 1 ... periods, of one run from
        the current (t, state); returns a :class:`.stroboscopic.StroboscopicResult`."""

    def trajectory(self, t_eval: ArrayLike) -> FlowSamples:
        """The flow from the current (t, state) sampled at ``t_eval`` (s, increasing, first
        value >= the current time), through the backend's ``simulate``. Engine angles are
        made continuous, which needs a grid that resolves the rotation (under half a turn
        between samples)."""
        t_eval = np.asarray(t_eval, dtype=float).ravel()
        if t_eval.size == 0 or t_eval[0] < self._time - 1e-12 * max(1.0, abs(self._time)):
            raise ValueError(f"t_eval must start at or after the system time {self._time} s")
        lead = t_eval[0] > self._time
        grid = np.concatenate([[self._time], t_eval]) if lead else t_eval
        t, y, status = self._simulate(grid, unwrap=True)
        if lead:
            t, y = t[1:], y[1:]
        if t.size:
            self._moved_to(t[-1], y[-1], status)
        else:
            self.status = status
        return FlowSamples(t=t, y=y, status=status)

    def _simulate(self, grid: FloatArray, *, unwrap: bool = False
                  ) -> tuple[FloatArray, FloatArray, str]:
        """One ``pendulab.simulate`` run from the current state at grid[0] (``unwrap``: make
        engine angles continuous, see :meth:`EngineSystem._simulate`)."""
        import pendulab
        from pendulab.trajectory import COORDINATES, RATES

        traj = pendulab.simulate(self._scenario, backend=self.backend, t_eval=grid,
                                 initial_state=self._state)
        y = np.stack([np.asarray(traj[v].values, float) for v in (*COORDINATES, *RATES)],
                     axis=1)
        t = np.asarray(traj["time"].values, float)
        return t, y, str(traj.attrs.get("status", "completed"))

    @abstractmethod
    def section(self, plane: Hyperplane | None, *, t_end: float, t_record: float = 0.0,
                dt_output: float | None = None):
        """Crossings of ``plane`` (sense ``plane.direction``; None: no section, the orbit
        only) in [t_record, t_end] s and the orbit sampled every ``dt_output`` s (default
        ``simulation.dt_output``) over that window, from the current (t, state); returns a
        :class:`.stroboscopic.SectionResult`."""

    @property
    @abstractmethod
    def convergence_checks(self) -> tuple[str, ...]:
        """The reruns :meth:`spectrum` offers as convergence checks."""

    @abstractmethod
    def spectrum(self, *, t_total: float, n_exponents: int | None = None,
                 transient: float | None = None, checks: tuple[str, ...] = ()):
        """Leading exponents (1/s, 8-D state without a phase variable) from the current
        (t, state): ``transient`` s (default ``lyapunov.transient``) aligning the basis, then
        ``t_total`` s averaged; ``checks`` from :attr:`convergence_checks`. Returns a
        :class:`.rig_lyapunov.CheckedSpectrum`; the system does not move."""

    def _output_grid(self, t_end: float, t_record: float, dt_output: float | None):
        dt = float(self._scenario.simulation.dt_output if dt_output is None else dt_output)
        # the same grid as poincare_section's, so every backend samples the same times
        t_orbit = np.arange(max(t_record, self._time), t_end, dt)
        if t_orbit.size == 0 or t_orbit[-1] < t_end:
            t_orbit = np.append(t_orbit, t_end)
        return t_orbit


# ---------------------------------------------------------------------------------------------


def _no_section() -> Hyperplane:
    # The phase plane needs an integration anyway; a section through phi1 = 0 costs nothing.
    return Hyperplane.coordinate("phi1", 0.0, 1)


class ReferenceSystem(RigSystem):
    """The reference model on the analyses' compiled integrator: samples landed on exactly,
    crossings located as integrator events, exponents from the variational equations."""

    backend = REFERENCE

    def orbit(self, periods: int, record_from: int = 0):
        from .stroboscopic import stroboscopic_map

        res = stroboscopic_map(self._scenario, periods=periods, record_from=record_from,
                               y0=self._state, t0=self._time)
        self._moved_to(res.t_final, res.y_final, res.status)
        return res

    def section(self, plane: Hyperplane | None, *, t_end: float, t_record: float = 0.0,
                dt_output: float | None = None):
        import dataclasses

        from .stroboscopic import poincare_section

        res = poincare_section(self._scenario, plane or _no_section(), t_end=t_end,
                               t_record=t_record, dt_output=dt_output, y0=self._state,
                               t0=self._time)
        if res.t_orbit.size:
            self._moved_to(res.t_orbit[-1], res.y_orbit[-1], res.status)
        if plane is None:
            res = dataclasses.replace(res, t=res.t[:0], points=res.points[:0], n_crossings=0)
        return res

    @property
    def convergence_checks(self) -> tuple[str, ...]:
        return ("tolerance", "regularization")

    def spectrum(self, *, t_total: float, n_exponents: int | None = None,
                 transient: float | None = None, checks: tuple[str, ...] = ()):
        from .rig_lyapunov import checked_spectrum

        kw: dict[str, Any] = {}
        if n_exponents is not None:
            kw["n_exponents"] = n_exponents
        if transient is not None:
            kw["transient"] = transient
        return checked_spectrum(self._scenario, checks=tuple(checks), y0=self._state,
                                t0=self._time, t_total=t_total, **kw)


# ---------------------------------------------------------------------------------------------


class _RunEnded(Exception):
    """An engine run inside the tangent loop met a bound: no exponents."""

    def __init__(self, status: str):
        super().__init__(status)
        self.status = status


class EngineSystem(RigSystem):
    """Any backend through ``pendulab.simulate`` (see the module docstring)."""

    def __init__(self, scenario, backend: str, state: ArrayLike | None = None, t: float = 0.0,
                 fd_noise: float | None = None):
        self.backend = backend
        self.fd_noise = float(FD_NOISE.get(backend, DEFAULT_FD_NOISE) if fd_noise is None
                              else fd_noise)
        super().__init__(scenario, state, t)

    def orbit(self, periods: int, record_from: int = 0):
        from .stroboscopic import StroboscopicResult

        periods, record_from = int(periods), int(record_from)
        if not 0 <= record_from < periods:
            raise ValueError(f"record_from = {record_from} must lie in [0, periods = "
                             f"{periods})")
        T = self.period
        t0 = self._time
        n_all = np.arange(0, periods + 1)
        t, y, status = self._simulate(t0 + n_all * T)
        m = y.shape[0]
        keep = slice(record_from + 1, m)
        if m:
            self._moved_to(t[-1], y[-1], status)
        else:
            self.status = status
        return StroboscopicResult(
            n=n_all[keep], t=t0 + n_all[keep] * T, y=np.ascontiguousarray(y[keep]),
            status=status, t_final=float(t0 + max(m - 1, 0) * T), y_final=self.state,
            periods_done=max(m - 1, 0), period=T, n_rhs=0, n_accepted=0, n_rejected=0)

    def _simulate(self, grid: FloatArray, *, unwrap: bool = False
                  ) -> tuple[FloatArray, FloatArray, str]:
        t, y, status = super()._simulate(grid)
        if unwrap and y.shape[0]:
            # Engines report angles in (-pi, pi]; a densely sampled orbit is made continuous,
            # anchored at the start state, so that a section such as phi1 = c means what it
            # means on the reference. Stroboscopic samples are left as they are: one period
            # may hold a whole turn, and the maps are 2 pi-periodic in the angles anyway.
            y = y.copy()
            for j in (2, 3):
                y[:, j] = np.unwrap(y[:, j])
                y[:, j] += 2.0 * math.pi * round((self._state[j] - y[0, j]) / (2.0 * math.pi))
        return t, y, status

    def section(self, plane: Hyperplane | None, *, t_end: float, t_record: float = 0.0,
                dt_output: float | None = None):
        from .stroboscopic import SectionResult

        t_orbit = self._output_grid(t_end, t_record, dt_output)
        t0 = self._time
        # the transient on the same spacing: the angles stay continuous from the start state
        dt = t_orbit[1] - t_orbit[0] if t_orbit.size > 1 else t_end - t0
        lead = np.arange(t0, t_orbit[0], dt) if dt > 0 else np.zeros(0)
        lead = lead[lead < t_orbit[0] - 1e-6 * dt]
        t, y, status = self._simulate(np.concatenate([lead, t_orbit]), unwrap=True)
        if t.size:
            self._moved_to(t[-1], y[-1], status)
        else:
            self.status = status
        window = t >= t_orbit[0]
        t, y = t[window], y[window]
        t_cross, points = section_crossings(t, y, plane) if plane is not None else (
            np.zeros(0), np.zeros((0, 8)))
        return SectionResult(t=t_cross, points=points, t_orbit=t, y_orbit=y, status=status,
                             n_crossings=int(t_cross.size))

    # ------------------------------------------------------------------------ tangents
    def fd_step(self, y: FloatArray, scale: float = 1.0) -> float:
        """Forward-difference step (state units) at ``y``: sqrt(fd_noise) (1 + |y|) times
        ``scale`` (see :data:`FD_NOISE`)."""
        return scale * math.sqrt(self.fd_noise) * (1.0 + float(np.linalg.norm(y)))

    def tangent_step(self, Q: ArrayLike, *, fd_scale: float = 1.0) -> tuple[FloatArray,
                                                                              FloatArray]:
        """One period of the state and of the tangent vectors ``Q`` (8, k): returns
        (P(y), DP(y) Q) with DP Q by forward differences, one engine run per column
        (step :meth:`fd_step`). Advances the system by one period."""
        Q = np.asarray(Q, dtype=float)
        y0, t0 = self._state, self._time
        y1 = self.step(1)
        if self.status != "completed":
            raise _RunEnded(self.status)
        phi = np.empty_like(Q)
        for c in range(Q.shape[1]):
            h = self.fd_step(y0, fd_scale)
            self._state, self._time = y0 + h * Q[:, c], t0
            self.step(1)
            if self.status != "completed":
                raise _RunEnded(self.status)
            phi[:, c] = (self._state - y1) / h
        self._moved_to(t0 + self.period, y1, "completed")
        return y1, phi

    def monodromy(self, *, fd_scale: float = 1.0) -> tuple[FloatArray, FloatArray] | None:
        """(P(y), DP(y)) at the current (t, state): the 8 x 8 Jacobian of one forcing period
        by forward differences (:meth:`tangent_step` on the identity, 9 engine runs), for the
        Floquet multipliers of an orbit. The system does not move; None when a run met a
        bound (:attr:`status` says which)."""
        y0, t0 = self._state, self._time
        try:
            image, M = self.tangent_step(np.eye(8), fd_scale=fd_scale)
        except _RunEnded as ended:
            self._state, self._time, self.status = y0, t0, ended.status
            return None
        self._state, self._time = y0, t0
        return image, M

    @property
    def convergence_checks(self) -> tuple[str, ...]:
        return ("fd_step",)

    def spectrum(self, *, t_total: float, n_exponents: int | None = None,
                 transient: float | None = None, checks: tuple[str, ...] = (),
                 fd_scale: float = 1.0, wider: float = 10.0, flag_sigma: float = 1.0):
        """QR on the stroboscopic map (re-orthonormalised every period T) with
        finite-difference tangents; ``t_total`` and ``transient`` are rounded to whole
        periods. Check "fd_step": the rerun with a ``wider`` times larger difference step."""
        from .rig_lyapunov import compare_spectra

        for name in checks:
            if name not in self.convergence_checks:
                raise ValueError(f"unknown convergence check {name!r} for the {self.backend} "
                                 f"backend (known: {', '.join(self.convergence_checks)})")
        base = self._qr_spectrum(t_total, n_exponents, transient, fd_scale)
        out = {"fd_step": self._qr_spectrum(t_total, n_exponents, transient,
                                            fd_scale * wider)} if "fd_step" in checks else {}
        return compare_spectra(base, out, flag_sigma)

    def _qr_spectrum(self, t_total: float, n_exponents: int | None, transient: float | None,
                     fd_scale: float):
        from .lyapunov import lyapunov_from_tangent_flow
        from .rig_lyapunov import RigLyapunovResult

        ly = self._scenario.lyapunov
        k = int(ly.n_exponents if n_exponents is None else n_exponents)
        if not 1 <= k <= 8:
            raise ValueError(f"scenario key 'lyapunov.n_exponents' = {k}: must be in 1..8")
        transient = float(ly.transient if transient is None else transient)
        T = self.period
        y0, t0 = self._state, self._time

        def advance(t: float, y: FloatArray, q: FloatArray):
            self._state, self._time = np.asarray(y, float).copy(), t
            return self.tangent_step(q, fd_scale=fd_scale)

        start = _time.perf_counter()
        spectrum, status = None, "completed"
        try:
            spectrum = lyapunov_from_tangent_flow(advance, y0, 8, k, t_total, T, transient,
                                                  t0=t0)
        except _RunEnded as ended:
            status = ended.status
        finally:
            self._state, self._time = y0, t0
            self.status = "completed"
        n_tr = int(round(transient / T))
        return RigLyapunovResult(spectrum, math.nan, status, t0 + n_tr * T,
                                 int(round(t_total / T)) * T, math.nan, math.nan,
                                 float(self._scenario.friction.eps), 0,
                                 _time.perf_counter() - start,
                                 convention=ENGINE_EXPONENT_CONVENTION)


def system_for(scenario, backend: str = REFERENCE, state: ArrayLike | None = None,
               t: float = 0.0) -> RigSystem:
    """The system of ``scenario`` on ``backend`` (any registered name), at (t, state).

    An unknown backend raises the registry's error, a scenario the engine cannot represent
    its ``UnsupportedScenario`` (a ScenarioError), both before any integration."""
    if backend == REFERENCE:
        return ReferenceSystem(scenario, state, t)
    from pendulab.registry import get_backend

    engine = get_backend(backend)  # an unknown name fails here, before any work
    check = getattr(engine, "check", None)
    if check is not None:
        check(scenario)  # and so does what the engine refuses (UnsupportedScenario)
    return EngineSystem(scenario, backend, state, t)
