"""Timestep-refinement studies: each engine's observed order, its error floor, and its error
against wall time (the speed-accuracy picture).

Generic over backends: a study varies one scenario key, the backend's *refinement knob*:

- an engine: ``backends.<engine>.<option>``, where ``<option>`` is the registered backend
  class's ``TIMESTEP_OPTION`` (None: no study) and the values its ``TIMESTEPS`` (when empty,
  ``base * 2**k``). The base value is the class's ``ACCURATE_OPTIONS[<option>]``, else the
  option's default in its ``OPTIONS`` (:class:`pendulab.backend.Backend`).
- the reference (adaptive): ``simulation.rtol`` (atol tied to it). Its "order" is then the
  tolerance proportionality of the error (1 for a well-behaved adaptive method).

The error of each run is the largest world-position error of M, m1, m2 against the truth
(:func:`pendulab.validation.metrics.compare`, ``pos_max``). The observed order is the slope of
``log(error)`` against ``log(step)`` fitted over the points above the floor; the floor is the
smallest error the refinement reaches, flagged as reached when halving the step no longer
divides the error by at least ``sqrt(2)`` (the error then comes from somewhere else: the cable
or joint compliance, the output resampling, the friction regularization...).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from pendulab.registry import get_backend

__all__ = ["ConvergencePoint", "ConvergenceStudy", "accurate_options", "refinement_knob",
           "observed_order", "convergence_study"]


def accurate_options(name: str) -> dict:
    """The registered backend's ``ACCURATE_OPTIONS`` (``{}`` when it declares none)."""
    return dict(get_backend(name).ACCURATE_OPTIONS)


@dataclass(frozen=True)
class Knob:
    """A refinement knob: the dotted scenario key, its base (accurate) value and the values."""

    key: str
    base: float
    values: tuple[float, ...]


def refinement_knob(name: str, *, full: bool = False) -> Knob | None:
    """The knob of backend ``name`` (None when it has no timestep option)."""
    if name == "reference":
        # Tolerances from loose to the truth's neighbourhood; the truth runs at 1e-12.
        vals = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9) if full else (1e-4, 1e-6, 1e-8)
        return Knob("simulation.rtol", 1e-8, vals)
    backend = get_backend(name)
    option = backend.TIMESTEP_OPTION
    if option is None:
        return None
    base = float(backend.ACCURATE_OPTIONS.get(option, backend.OPTIONS[option].default))
    declared = backend.TIMESTEPS
    if declared:
        vals = tuple(sorted((float(v) for v in declared), reverse=True))
        if not full:
            # CI: three values, the base (accurate) one and coarser (cheap) ones first, finer
            # ones only to make up three points
            coarse = [v for v in vals if v >= base * (1 - 1e-9)][-3:]
            finer = [v for v in vals if v < base * (1 - 1e-9)]
            vals = tuple(coarse + finer[: max(0, 3 - len(coarse))])
    else:
        factors = (16, 8, 4, 2, 1, 0.5) if full else (4, 2, 1)
        vals = tuple(base * f for f in factors)
    return Knob(f"backends.{name}.{option}", base, vals)


@dataclass
class ConvergencePoint:
    """One refinement run: knob value, error (m), wall time (s), status."""

    value: float
    error: float
    wall_time: float
    status: str


@dataclass
class ConvergenceStudy:
    backend: str
    scenario: str
    key: str
    points: list[ConvergencePoint] = field(default_factory=list)
    order: float = math.nan
    floor: float = math.nan
    floor_reached: bool = False
    note: str = ""

    def metrics(self) -> dict[str, float]:
        """Gated numbers: the error at the base value and the floor (m); the order is
        informational (it depends on where the floor starts)."""
        return {"conv_floor": self.floor, "conv_order": self.order}


def observed_order(steps, errors) -> tuple[float, float, bool]:
    """(order, floor, floor_reached) from steps (any unit) and errors (m), see module doc."""
    h = np.asarray(steps, dtype=float)
    e = np.asarray(errors, dtype=float)
    ok = np.isfinite(e) & (e > 0) & np.isfinite(h) & (h > 0)
    h, e = h[ok], e[ok]
    if h.size == 0:
        return math.nan, math.nan, False
    order_idx = np.argsort(h)[::-1]  # coarse to fine
    h, e = h[order_idx], e[order_idx]
    floor = float(np.min(e))
    # walk from coarse to fine; stop where refinement stops paying (the floor)
    keep = [0]
    reached = False
    for i in range(1, h.size):
        gain = math.log(e[i - 1] / e[i]) / math.log(h[i - 1] / h[i]) if e[i] > 0 else math.inf
        if gain < 0.5:
            reached = True
            break
        keep.append(i)
    if len(keep) < 2:
        return math.nan, floor, reached
    slope = np.polyfit(np.log(h[keep]), np.log(e[keep]), 1)[0]
    return float(slope), floor, reached


def convergence_study(scenario, backend: str, ref, *, overrides: dict | None = None,
                      full: bool = False, horizon: float | None = None) -> ConvergenceStudy:
    """Run ``scenario`` on ``backend`` at every value of its knob and compare with ``ref``.

    ``overrides`` (dotted keys) apply to every run (the knob's own key is then set on top).
    """
    import pendulab
    from pendulab.validation.metrics import compare

    knob = refinement_knob(backend, full=full)
    study = ConvergenceStudy(backend, scenario.full_name, knob.key if knob else "")
    if knob is None:
        study.note = "no timestep option: no refinement study"
        return study
    base = dict(overrides or {})
    for v in knob.values:
        ov = {**base, knob.key: float(v)}
        if knob.key == "simulation.rtol":
            ov["simulation.atol"] = float(v)
        sc = scenario.replace(**ov)
        t = time.perf_counter()
        try:
            traj = pendulab.simulate(sc, backend=backend)
        except Exception as exc:  # a coarse step an engine refuses is a point, not a crash
            study.points.append(ConvergencePoint(float(v), math.nan, time.perf_counter() - t,
                                                 f"failed: {exc}"))
            continue
        wall = float(traj.attrs.get("wall_time", time.perf_counter() - t))
        err = compare(traj, ref, scenario, horizon=horizon)["pos_max"]
        study.points.append(ConvergencePoint(float(v), err, wall, traj.attrs.get("status")))
    study.order, study.floor, study.floor_reached = observed_order(
        [p.value for p in study.points], [p.error for p in study.points])
    return study
