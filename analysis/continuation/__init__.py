"""Periodic orbits of forced systems: Newton shooting on the stroboscopic (period-k) map,
pseudo-arclength continuation in a parameter, Floquet multipliers and stability, and the
detection and location of folds, period doublings and Neimark-Sacker bifurcations, with
branch switching at a period doubling.

The core works on one interface, a period map ``P(y, p) -> MapValue(state, monodromy,
parameter_derivative)`` (:mod:`.period_map`); :func:`continue_orbits` adapts any ODE to it,
:class:`.rig_map.RigPeriodMap` the rig on the reference (exact monodromy) and
:class:`.engine_map.EnginePeriodMap` the rig on any engine (finite-difference monodromy, its
independent runs in batches through :mod:`.engine_runs`, e.g. on worker processes), and
:func:`.engine_branch.track_branch` continues an engine's branch along the reference's.
:func:`continue_bifurcation_curve` continues a located point in a second parameter.
"""

from __future__ import annotations

from .arclength import Accepted, Branch, ContinuationSettings, branch_tangent, continue_branch
from .bifurcations import Bifurcation, locate_bifurcations
from .floquet import TEST_FUNCTIONS, crossing_pair, is_stable, multipliers, test_values
from .generic import continue_orbits
from .ode_map import OdePeriodMap, finite_difference_jacobian
from .period_map import IteratedMap, MapValue, PeriodMap, PeriodMapError
from .shooting import (
    NewtonResult,
    NewtonStatus,
    correct_on_branch,
    solve_orbit,
    solve_orbit_chord,
)
from .switching import switch_period_doubling
from .two_param import BifurcationCurve, CurveSettings, continue_bifurcation_curve

__all__ = [
    "Accepted",
    "Bifurcation",
    "BifurcationCurve",
    "CurveSettings",
    "Branch",
    "ContinuationSettings",
    "IteratedMap",
    "MapValue",
    "NewtonResult",
    "NewtonStatus",
    "OdePeriodMap",
    "PeriodMap",
    "PeriodMapError",
    "TEST_FUNCTIONS",
    "branch_tangent",
    "continue_bifurcation_curve",
    "continue_branch",
    "continue_orbits",
    "correct_on_branch",
    "crossing_pair",
    "finite_difference_jacobian",
    "is_stable",
    "locate_bifurcations",
    "multipliers",
    "solve_orbit",
    "solve_orbit_chord",
    "switch_period_doubling",
    "test_values",
]
