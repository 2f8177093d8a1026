"""The period map of the rig on a multibody engine, in one scenario key: the adaptor from an
:class:`pendulab.analysis.system.EngineSystem` to :class:`.period_map.PeriodMap`.

An engine has no variational equations, so the monodromy is a forward difference of the
period map, one engine run per state column, with the step the engine's own measured noise
gives (:meth:`EngineSystem.fd_step`: ``h = sqrt(noise) (1 + |y|)``, where the truncation error
``h |P''|`` and the noise error ``noise / h`` balance). :func:`monodromy_step_study` checks that
choice: the leading multipliers at steps ``h / 10 ... 10 h`` must agree. ``dP/dp`` is a
forward difference too (it only steers the predictor and the bordered Newton matrix).

Every run restarts the engine from the 8-state at phase 0 (t = ``t0``), so one map evaluation
costs 1 + 8 + 1 engine runs of one forcing period (:attr:`EnginePeriodMap.n_runs` counts them),
all independent: they go to the engine as one batch through a runner (:mod:`.engine_runs`),
which may spread them over worker processes.
Engines report angles in (-pi, pi]: the image's angles are moved by whole turns next to the
argument's, so a fixed point on the reference's branch of the angles is one here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pendulab.errors import ScenarioError

from ..system import EngineSystem, system_for
from .engine_runs import RunBatch, SerialRuns
from .floquet import multipliers
from .period_map import MapValue, PeriodMapError

__all__ = ["EnginePeriodMap", "StepStudy", "monodromy_step_study", "engine_newton_tol"]

N = 8
ANGLES = (2, 3)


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
    t0: the phase-0 time, s; runner: where the 10 independent runs of one evaluation with
    derivatives go (:mod:`.engine_runs`; default :class:`.engine_runs.SerialRuns` in this
    process). The image of the last state-only run is kept: an evaluation with derivatives at
    the same ``(y, p)`` (a converged corrector's) reuses it instead of running it again.
    """

    def __init__(self, scenario, key: str, backend: str, *, fd_scale: float = 1.0,
                 fd_noise: float | None = None, t0: float = 0.0,
                 runner: RunBatch | None = None):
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
        self.runner = runner if runner is not None else SerialRuns(system, key, self.t0)
        self.n_runs = 0
        self.n_maps = 0  # evaluations with the monodromy
        self._last: tuple[bytes, float, np.ndarray] | None = None

    def _check(self, p: float) -> None:
        try:
            self.system.set_parameter(self.key, float(p))
        except (ScenarioError, ValueError) as exc:  # the branch left the key's domain
            raise PeriodMapError(f"{self.key} = {p}: {exc}") from None
        try:
            period = self.system.period
        except ValueError as exc:  # no forcing period (omega = 0)
            raise PeriodMapError(f"{self.key} = {p}: {exc}") from None
        if not period > 0.0:
            raise PeriodMapError(f"{self.key} = {p}: no positive forcing period ({period} s)")

    def _wrapped(self, y: np.ndarray, out: np.ndarray) -> np.ndarray:
        for j in ANGLES:  # whole turns next to the argument's angle
            out[j] += 2.0 * math.pi * round((y[j] - out[j]) / (2.0 * math.pi))
        return out

    def _runs(self, states: np.ndarray, params: list[float]) -> list[np.ndarray]:
        """The wrapped images of a batch of runs; PeriodMapError when one did not complete."""
        got = self.runner(states, params)
        self.n_runs += len(params)
        images = []
        for y, p, run in zip(states, params, got, strict=True):
            if run.image is None:
                raise PeriodMapError(f"{self.key} = {p}: the {self.backend} period run ended "
                                     f"with {run.status!r}")
            images.append(self._wrapped(y, run.image))
        return images

    def state_map(self, y: np.ndarray, p: float) -> np.ndarray:
        """``P(y, p)``: one engine run of one forcing period."""
        self._check(p)
        y = np.asarray(y, dtype=float)[:N]
        image = self._runs(y[None, :], [float(p)])[0]
        self._last = (y.tobytes(), float(p), image)
        return image.copy()

    def step(self, y: np.ndarray) -> float:
        """The forward-difference step in the state at ``y`` (state units)."""
        return self.system.fd_step(np.asarray(y, float), self.fd_scale)

    def _batch(self, y: np.ndarray, p: float, hp: float | None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(P(y, p), dP/dy, dP/dp or None) from one batch of runs: the base run (unless kept
        from the last state-only run), one per state column and, when ``hp`` is given, one at
        ``p + hp``."""
        self._check(p)
        if hp is not None:
            self._check(p + hp)
            self._check(p)
        h = self.step(y)
        columns = y[None, :] + h * np.eye(N)
        kept = self._last is not None and self._last[:2] == (y.tobytes(), float(p))
        states = [columns] if kept else [y[None, :], columns]
        params = [float(p)] * (N + (0 if kept else 1))
        if hp is not None:
            states.append(y[None, :])
            params.append(float(p + hp))
        images = self._runs(np.vstack(states), params)
        base = self._last[2].copy() if kept else images.pop(0)
        M = (np.array(images[:N]).T - base[:, None]) / h
        dp = (images[N] - base) / hp if hp is not None else None
        return base, M, dp

    def monodromy(self, y: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
        """(P(y, p), forward-difference dP/dy): 9 runs (8 when the base run is kept)."""
        base, M, _ = self._batch(np.asarray(y, dtype=float)[:N], p, None)
        return base, M

    def __call__(self, y: np.ndarray, p: float) -> MapValue:
        self.n_maps += 1
        hp = math.sqrt(self.fd_noise) * (1.0 + abs(p)) * self.fd_scale
        base, M, dp = self._batch(np.asarray(y, dtype=float)[:N], p, hp)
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
