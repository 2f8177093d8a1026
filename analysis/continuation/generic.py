"""``continue_orbits``: continuation of the forced periodic orbits of any ODE
``y' = f(t, y, p)`` whose forcing has period ``period(p)``."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from .arclength import Branch, ContinuationSettings, continue_branch
from .ode_map import OdePeriodMap
from .period_map import IteratedMap

__all__ = ["continue_orbits"]


def continue_orbits(f: Callable[[float, np.ndarray, float], np.ndarray], y0, p_start: float,
                    p_stop: float, *, period: Callable[[float], float],
                    jac: Callable[[float, np.ndarray, float], np.ndarray] | None = None,
                    period_multiple: int = 1, t0: float = 0.0, method: str = "DOP853",
                    rtol: float = 1e-10, atol: float = 1e-12,
                    settings: ContinuationSettings | None = None,
                    on_point: Callable[[float], None] | None = None, **step_control) -> Branch:
    """Continue the period-k orbit through ``y0`` (state at ``t0``) from ``p_start`` to
    ``p_stop``.

    f: right-hand side ``f(t, y, p)``; jac: its ``df/dy`` (finite differences without it);
    period: the forcing period ``T(p)`` (s); period_multiple: k, the orbit's period in forcing
    periods; rtol, atol: solve_ivp tolerances; step_control: fields of
    :class:`ContinuationSettings` (ds, ds_max, newton_tol, ...) overriding ``settings``.

    Returns a :class:`Branch` with arrays ``p``, ``y``, ``multipliers``, ``stable`` and the
    located ``bifurcations`` (kind fold | period_doubling | neimark_sacker, ``p``,
    ``multipliers``); ``status`` says why it ended ("completed" at ``p_stop``).
    """
    cfg = settings or ContinuationSettings()
    if step_control:
        cfg = dataclasses.replace(cfg, **step_control)
    one_period = OdePeriodMap(f, period, jac=jac, t0=t0, method=method, rtol=rtol, atol=atol)
    period_map = one_period if period_multiple == 1 else IteratedMap(one_period,
                                                                     period_multiple)
    return continue_branch(period_map, np.asarray(y0, dtype=float), p_start, p_stop,
                           period=period_multiple, settings=cfg, on_point=on_point)
