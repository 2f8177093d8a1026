"""Two-parameter continuation on the rig: the curves of the bifurcations located on a branch
(:func:`.rig.continue_rig`) continued in a second scenario key, on any backend."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

from .rig import RigContinuation
from .two_param import BifurcationCurve, CurveSettings, MapFamily, continue_bifurcation_curve

__all__ = ["rig_family", "curve_settings", "continue_rig_curves"]


def rig_family(scenario, key: str, key2: str, backend: str = "reference", *,
               rtol: float = 1e-10, atol: float = 1e-10,
               fd_noise: float | None = None) -> MapFamily:
    """``v -> `` the period map in ``key`` of ``scenario`` with ``key2`` set to ``v``."""
    if backend == "reference":
        from .rig_map import RigPeriodMap

        return lambda v: RigPeriodMap(scenario.replace(**{key2: float(v)}), key, rtol=rtol,
                                      atol=atol)
    from .engine_map import EnginePeriodMap

    return lambda v: EnginePeriodMap(scenario.replace(**{key2: float(v)}), key, backend,
                                     fd_noise=fd_noise)


def curve_settings(span: float, backend: str = "reference",
                   fd_noise: float | None = None) -> CurveSettings:
    """Steps from the second key's range ``span`` (its units); on an engine Newton to its
    noise and the condition's gradient by steps of noise^(1/3) (a difference of a
    finite-difference monodromy)."""
    cfg = CurveSettings(ds=abs(span) / 8, ds_max=abs(span) / 3, ds_min=abs(span) * 1e-6,
                        newton_tol=1e-9)
    if backend == "reference":
        return cfg
    from ..system import DEFAULT_FD_NOISE, FD_NOISE
    from .engine_map import engine_newton_tol

    noise = fd_noise if fd_noise is not None else FD_NOISE.get(backend, DEFAULT_FD_NOISE)
    return dataclasses.replace(cfg, newton_tol=engine_newton_tol(noise),
                               fd_rel=max(cfg.fd_rel, math.pow(noise, 1.0 / 3.0)))


def continue_rig_curves(run: RigContinuation, scenario, key2: str, start2: float,
                        stop2: float, *, kinds: tuple[str, ...] | None = None,
                        fd_noise: float | None = None,
                        on_point: Callable[[float], None] | None = None
                        ) -> list[BifurcationCurve]:
    """The curve of every located bifurcation of ``run`` (of a kind in ``kinds``; None: all)
    from ``key2`` = ``start2`` (the value ``run`` was computed at) to ``stop2``."""
    family = rig_family(scenario, run.key, key2, run.backend, rtol=run.rtol, atol=run.atol,
                        fd_noise=fd_noise)
    cfg = curve_settings(stop2 - start2, run.backend, fd_noise)
    return [continue_bifurcation_curve(family, b, start2, stop2, settings=cfg,
                                       on_point=on_point)
            for b in run.branch.bifurcations
            if b.located and (kinds is None or b.kind in kinds)]
