"""The period map of the rig on a multibody engine, in one scenario key: the adaptor from an
:class:`pendulab.analysis.system.EngineSystem` to :class:`.period_map.PeriodMap`.

An engine has no variational equations, so the monodromy is a forward difference of the
period map, one engine run per state column, with the step the engine's own measured noise
gives (:meth:`EngineSystem.fd_step`: ``h = sqrt(noise) (1 + |y|)``, where the truncation error
``h |P''|`` and the noise error ``noise / h`` balance). :func:`monodromy_step_study` checks that
choice: the leading multipliers at steps ``h / 10 ... 10 h`` must agree. ``dP/dp`` is a
forward difference too (it only steers the predictor and the bordered Newton matrix).

Every run restarts the engine from the 8-state at phase 0 (t = ``t0``), so one map evaluation
costs 1 + 8 + 1 engine runs of one forcing period; :attr:`EnginePeriodMap.n_runs` counts them.
Engines report angles in (-pi, pi]: the image's angles are moved by whole turns next to the
argument's, so a fixed point on the reference's branch of the angles is one here too.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from pendulab import progress
from pendulab.errors import ScenarioError

from ..system import EngineSystem, system_for
from .floquet import multipliers
from .period_map import MapValue, PeriodMapError

__all__ = ["EnginePeriodMap", "StepStudy", "monodromy_step_study", "engine_newton_tol"]

N = 8
ANGLES = (2, 3)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """No progress bar per one-period run (the continuation shows its own)."""
    was = progress.enabled()
    progress.set_enabled(False)
    try:
        yield
    finally:
        progress.set_enabled(was)


def engine_newton_tol(fd_noise: float) -> float:
    """Newton tolerance on an engine (state units per unit of 1 + |y|): 100 times the noise
    of its period map, which the residual cannot go below, and never under 1e-9 (an orbit
    off by 1e-9 moves the multipliers by ~1e-9 |dM/dy|, far below a finite-difference
    monodromy's own error)."""
    return max(1e-9, 100.0 * fd_noise)


class EnginePeriodMap:
    """``P(y, p)``: one forcing period of ``scenario`` on ``backend`` with the key ``key`` set
    to ``p``, the monodromy by forward differences.

    fd_scale: multiplies the engine's finite-difference step (the step study varies it);
    fd_noise: the engine's period-map noise (default :data:`pendulab.analysis.system.FD_NOISE`);
    t0: the phase-0 time, s.
    """

    def __init__(self, scenario, key: str, backend: str, *, fd_scale: float = 1.0,
                 fd_noise: float | None = None, t0: float = 0.0):
        self.scenario = scenario
        self.key = key
        self.backend = backend
        self.fd_scale = float(fd_scale)
        self.t0 = float(t0)
        system = system_for(scenario, backend)  # the engine's refusals surface here
        if not isinstance(system, EngineSystem):
            raise ValueError(f"backend {backend!r}: the reference has exact monodromies "
                             "(RigPeriodMap)")
        if fd_noise is not None:
            system.fd_noise = float(fd_noise)
        self.system = system
        self.fd_noise = system.fd_noise
        self.n_runs = 0
        self.n_maps = 0  # evaluations with the monodromy
        self._p: float | None = None

    def _set(self, p: float) -> None:
        if p != self._p:
            try:
                self.system.set_parameter(self.key, float(p))
            except (ScenarioError, ValueError) as exc:  # the branch left the key's domain
                raise PeriodMapError(f"{self.key} = {p}: {exc}") from None
            self._p = p

    def _wrapped(self, y: np.ndarray, out: np.ndarray) -> np.ndarray:
        for j in ANGLES:  # whole turns next to the argument's angle
            out[j] += 2.0 * math.pi * round((y[j] - out[j]) / (2.0 * math.pi))
        return out

    def _failed(self, p: float) -> PeriodMapError:
        return PeriodMapError(f"{self.key} = {p}: the {self.backend} period run ended with "
                              f"{self.system.status!r}")

    def state_map(self, y: np.ndarray, p: float) -> np.ndarray:
        """``P(y, p)``: one engine run of one forcing period."""
        self._set(p)
        y = np.asarray(y, dtype=float)[:N]
        self.system.reinit(y, self.t0)
        with _quiet():
            try:
                out = self.system.step(1)
            except ValueError as exc:  # no forcing period (omega = 0)
                raise PeriodMapError(f"{self.key} = {p}: {exc}") from None
        self.n_runs += 1
        if self.system.status != "completed":
            raise self._failed(p)
        return self._wrapped(y, out)

    def step(self, y: np.ndarray) -> float:
        """The forward-difference step in the state at ``y`` (state units)."""
        return self.system.fd_step(np.asarray(y, float), self.fd_scale)

    def monodromy(self, y: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
        """(P(y, p), forward-difference dP/dy): :meth:`EngineSystem.monodromy`, 9 runs."""
        self._set(p)
        y = np.asarray(y, dtype=float)[:N]
        self.system.reinit(y, self.t0)
        with _quiet():
            got = self.system.monodromy(fd_scale=self.fd_scale)
        self.n_runs += N + 1
        if got is None:
            raise self._failed(p)
        image, M = got
        return self._wrapped(y, image.copy()), M

    def __call__(self, y: np.ndarray, p: float) -> MapValue:
        self.n_maps += 1
        base, M = self.monodromy(y, p)
        hp = math.sqrt(self.fd_noise) * (1.0 + abs(p)) * self.fd_scale
        dp = (self.state_map(y, p + hp) - base) / hp
        return MapValue(base, M, dp)


@dataclass(frozen=True)
class StepStudy:
    """Multipliers of one orbit at several finite-difference steps.

    scales: the step multiples of the engine's own step; multipliers: complex, shape
    (len(scales), 8), by decreasing modulus; spread: the largest distance of the leading
    ``n_leading`` multipliers from those at scale 1; n_leading: how many were compared.
    """

    scales: tuple[float, ...]
    multipliers: np.ndarray
    spread: float
    n_leading: int

    def stable_within(self, tol: float) -> bool:
        return bool(self.spread <= tol)


def _matched(reference: np.ndarray, other: np.ndarray) -> float:
    """Largest distance from each of ``reference`` to its nearest in ``other``."""
    return float(max(np.min(np.abs(other - m)) for m in reference))


def monodromy_step_study(scenario, key: str, backend: str, y: np.ndarray, p: float, *,
                         scales: tuple[float, ...] = (0.1, 1.0, 10.0), n_leading: int = 4,
                         fd_noise: float | None = None) -> StepStudy:
    """The multipliers at ``y`` (an orbit, or any state) for each step multiple in
    ``scales``; ``spread`` says how far the leading ``n_leading`` move from those at the
    engine's own step (scale 1 is added when missing)."""
    scales = tuple(sorted(set(scales) | {1.0}))
    out = []
    for s in scales:
        m = EnginePeriodMap(scenario, key, backend, fd_scale=s, fd_noise=fd_noise)
        out.append(multipliers(m.monodromy(y, p)[1]))
    mus = np.array(out)
    own = mus[scales.index(1.0)][:n_leading]
    spread = max(_matched(own, row) for row in mus)
    return StepStudy(scales, mus, spread, n_leading)
