"""The period map of the rig on the reference, in one scenario key: the adaptor from a scenario
to :class:`.period_map.PeriodMap`.

``P(y, p)`` integrates the 8-D state and its 8 x 8 variational matrix (``Phi' = J Phi``,
:func:`..rig_system.rhs_tangent`, the generated Jacobian) over one forcing period from
``t0`` on the compiled kernel, so the monodromy is exact to the integration tolerance.
``dP/dp`` for an arbitrary scenario key is a central difference of two state-only runs (it
only steers the predictor and the bordered Newton matrix; orbits and multipliers do not depend
on it). A run that meets an l1 bound raises :class:`.period_map.PeriodMapError`, which Newton
reports as the status "map_failed".
"""

from __future__ import annotations

import numpy as np
from pendulab.backends.reference import integrator as I
from pendulab.backends.reference.backend import _status_name
from pendulab.models import kernel as K
from pendulab.models.parameters import pack

from pendulab.errors import ScenarioError

from .. import rig_system as R
from ..stroboscopic import forcing_period
from .period_map import MapValue, PeriodMapError

__all__ = ["RigPeriodMap"]

N = 8
_DIRECTIONS = np.array(K.DIRECTIONS, dtype=np.int64)


class RigPeriodMap:
    """``P(y, p)``: one forcing period of ``scenario`` with the key ``key`` set to ``p``.

    rtol, atol: tolerances of the compiled integrator (dimensionless, SI state units), on the
    state and the variational matrix alike; method: "dopri5" or "dop853"; t0: the phase-0
    time, s; rel_step: relative central-difference step in ``p`` for ``dP/dp``.
    """

    def __init__(self, scenario, key: str, *, rtol: float = 1e-10, atol: float = 1e-10,
                 method: str = "dop853", t0: float = 0.0, rel_step: float = 1e-5):
        if not R.supports(scenario):
            raise ScenarioError(
                "the variational equations cover friction.model 'none'/'coulomb_viscous' with "
                f"rig.cable = 'bilateral'; got friction.model = {scenario.friction.model!r}, "
                f"rig.cable = {scenario.rig.cable!r}")
        if method not in I.METHODS:
            raise ScenarioError(f"integrator method {method!r}: one of {sorted(I.METHODS)}")
        self.scenario = scenario
        self.key = key
        self.rtol, self.atol = float(rtol), float(atol)
        self.code = I.METHODS[method]
        self.t0 = float(t0)
        self.rel_step = float(rel_step)
        self.n_rhs = 0
        self._cache: dict[float, tuple] = {}

    def at(self, p: float | None):
        """The scenario with the key at ``p`` (a ScenarioError names a bad value)."""
        if p is None:
            return self.scenario
        if p not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            sc = self.scenario.replace(**{self.key: float(p)})
            self._cache[p] = (sc, pack(sc).p, forcing_period(sc))
        return self._cache[p][0]

    def _run(self, rhs, Y: np.ndarray, p: float) -> np.ndarray:
        self.at(p)
        sc, packed, T = self._cache[p]
        out = I.integrate(rhs, R.events, R.jump, K.N_EVENTS, _DIRECTIONS, self.t0, Y, 0, packed,
                          np.array([self.t0 + T]), self.rtol, np.array([self.atol]), self.code,
                          0.0, np.inf, sc.simulation.max_steps, True, 1)
        self.n_rhs += int(out.n_rhs)
        status = int(out.status)
        if status != I.COMPLETED or int(out.n_out) < 1:
            name = "diverged" if status == I.DIVERGED else _status_name(status)
            raise PeriodMapError(f"{self.key} = {p}: the period run ended with {name!r}")
        return out.y_final

    def state_map(self, y: np.ndarray, p: float) -> np.ndarray:
        """``P(y, p)`` without tangents."""
        return self._run(R.rhs, np.asarray(y, dtype=float)[:N].copy(), p)[:N].copy()

    def __call__(self, y: np.ndarray, p: float) -> MapValue:
        Y = np.zeros(R.tangent_size(N))
        Y[:N] = np.asarray(y, dtype=float)[:N]
        Y[N:N + N * N] = np.eye(N).ravel()
        end = self._run(R.rhs_tangent, Y, p)
        h = self.rel_step * (1.0 + abs(p))
        dp = (self.state_map(y, p + h) - self.state_map(y, p - h)) / (2.0 * h)
        return MapValue(end[:N].copy(), end[N:N + N * N].reshape(N, N).copy(), dp)
