"""The period map of the rig on the reference, in one scenario key: the adaptor from a scenario
to :class:`.period_map.PeriodMap`.

``P(y, p)`` integrates the 8-D state and its 8 x 8 variational matrix (``Phi' = J Phi``, the
kernel's ``rhs_tangent`` with the generated Jacobian) over one forcing period from ``t0``
through the rig's door into the compiled integrator (:func:`pendulab.integrator.integrate_rig`,
analysis path), so the monodromy is exact to the integration tolerance. ``dP/dp`` for an
arbitrary scenario key is a central difference of two state-only runs (it only steers the
predictor and the bordered Newton matrix; orbits and multipliers do not depend on it). A run
that meets an l1 bound raises :class:`.period_map.PeriodMapError`, which Newton reports as the
status "map_failed".
"""

from __future__ import annotations

import numpy as np

from pendulab.errors import ScenarioError
from pendulab.integrator import integrate_rig
from pendulab.integrator.rig import RigRun, analysis_path

from ..forcing import forcing_period
from .period_map import MapValue, PeriodMapError

__all__ = ["RigPeriodMap"]

N = 8
METHODS = ("dopri5", "dop853")


class RigPeriodMap:
    """``P(y, p)``: one forcing period of ``scenario`` with the key ``key`` set to ``p``.

    rtol, atol: tolerances of the compiled integrator (dimensionless, SI state units), on the
    state and the variational matrix alike; method: "dopri5" or "dop853"; t0: the phase-0
    time, s; rel_step: relative central-difference step in ``p`` for ``dP/dp``.
    """

    def __init__(self, scenario, key: str, *, rtol: float = 1e-10, atol: float = 1e-10,
                 method: str = "dop853", t0: float = 0.0, rel_step: float = 1e-5):
        if not analysis_path(scenario):
            raise ScenarioError(
                "the variational equations cover friction.model 'none'/'coulomb_viscous' with "
                f"rig.cable = 'bilateral'; got friction.model = {scenario.friction.model!r}, "
                f"rig.cable = {scenario.rig.cable!r}")
        if method not in METHODS:
            raise ScenarioError(f"integrator method {method!r}: one of {list(METHODS)}")
        self.scenario = scenario
        self.key = key
        self.rtol, self.atol = float(rtol), float(atol)
        self.method = method
        self.t0 = float(t0)
        self.rel_step = float(rel_step)
        self.n_rhs = 0
        self.n_maps = 0  # evaluations with the monodromy
        self._cache: dict[float, tuple] = {}

    def at(self, p: float):
        """(scenario with the key at ``p``, its forcing period T in s); a ScenarioError names a
        bad value."""
        if p not in self._cache:
            if len(self._cache) > 8:
                self._cache.clear()
            sc = self.scenario.replace(**{self.key: float(p)})
            self._cache[p] = (sc, forcing_period(sc))
        return self._cache[p]

    def _run(self, y: np.ndarray, p: float, tangents: int) -> RigRun:
        sc, T = self.at(p)
        run = integrate_rig(sc, [self.t0 + T], np.asarray(y, dtype=float)[:N], t0=self.t0,
                            land_on_eval=True, tangents=tangents, method=self.method,
                            rtol=self.rtol, atol=self.atol, event_capacity=1, analysis=True)
        self.n_rhs += int(run.n_rhs)
        if not run.completed or run.t.size < 1:
            raise PeriodMapError(f"{self.key} = {p}: the period run ended with {run.status!r}")
        return run

    def state_map(self, y: np.ndarray, p: float) -> np.ndarray:
        """``P(y, p)`` without tangents."""
        return self._run(y, p, 0).y_final[:N].copy()

    def __call__(self, y: np.ndarray, p: float) -> MapValue:
        self.n_maps += 1
        run = self._run(y, p, N)
        h = self.rel_step * (1.0 + abs(p))
        dp = (self.state_map(y, p + h) - self.state_map(y, p - h)) / (2.0 * h)
        return MapValue(run.y_final[:N].copy(), run.tangents_final.copy(), dp)
