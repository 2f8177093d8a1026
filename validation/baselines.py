"""Checked-in thresholds per (backend, scenario, metric) and the regression check.

``validation/baselines.toml`` holds one table per backend and scenario (study names included:
``"convergence:<scenario>"``, ``"orbit:<scenario>"``)::

    [mujoco."engine_agreement:quick"]
    pos_max = 2.4e-05        # m; a run regresses when its value exceeds the threshold
    t_exceed = 1.0           # s; higher-is-better metrics regress when the value is below

The gate cannot pass by omission: every (backend, scenario) pair a run measures, and every
gated metric it measures as a finite number, must have a finite threshold in the file; a
missing pair, a missing metric or a non-finite threshold is a :class:`BaselineError` (a user
error, exit code 2), never a pass. ``--update-baselines`` is the only way to create entries.

A threshold is written by ``--update-baselines`` from a measured value with a margin
(:func:`threshold_from`): twice the value for errors (deterministic runs repeat to the last
bits on one machine; the margin absorbs other CPUs and library builds, while a real
regression such as a 10x coarser timestep moves errors by 10x or more), the value itself for
higher-is-better metrics (0.9 times the value for ``t_exceed``), and the count plus one tenth
of the omega grid for orbit-diagram mismatch counts. The file is rewritten only when asked;
entries of (backend, scenario) pairs not in the run are kept.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from pendulab.output import write_text_atomic
from pendulab.scenario import ScenarioError
from pendulab.validation.metrics import HIGHER_IS_BETTER, INFORMATIONAL

__all__ = ["DEFAULT_PATH", "GATED", "BaselineError", "Regression", "load_baselines",
           "save_baselines", "threshold_from", "check", "update"]

DEFAULT_PATH = Path(__file__).with_name("baselines.toml")

# What the gate looks at for a time-history comparison (the rest is in the report).
GATED = ("pos_max", "pos_rms", "l1_max", "phi1_max", "phi2_max", "cable_drift", "tension_max",
         "energy_max", "t_exceed", "coverage", "status_match",
         "conv_floor", "orbit_distance_median", "orbit_period_mismatch", "orbit_gap_mismatch",
         "orbit_disagree", "orbit_period_one_missing",
         "bif_param_error", "bif_multiplier_error")
# Floors (in the metric's unit) so that a metric measured as 0 (the reference against itself)
# gets a threshold that rounding on another machine does not cross.
ABS_FLOOR = {"cable_drift": 1e-9, "tension_max": 1e-9, "energy_max": 1e-9}
ERROR_FLOOR = 1e-12
MARGIN = 2.0
COUNT_METRICS = frozenset({"orbit_period_mismatch", "orbit_gap_mismatch", "orbit_disagree"})


class BaselineError(ScenarioError):
    """The baselines file does not cover what the run measured, or holds a meaningless value."""


@dataclass(frozen=True)
class Regression:
    backend: str
    scenario: str
    metric: str
    value: float
    threshold: float

    @property
    def direction(self) -> str:
        return ">=" if self.metric in HIGHER_IS_BETTER else "<="


def load_baselines(path: str | Path | None = None) -> dict[str, dict[str, dict[str, float]]]:
    """{backend: {scenario: {metric: threshold}}}; a missing file is an empty set."""
    p = Path(path) if path is not None else DEFAULT_PATH
    if not p.exists():
        if path is not None:
            raise ScenarioError(f"baselines file '{p}': not found")
        return {}
    try:
        data = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"baselines file '{p}': invalid TOML ({exc})") from None
    out: dict[str, dict[str, dict[str, float]]] = {}
    for backend, scen in data.items():
        if not isinstance(scen, dict):
            raise ScenarioError(f"baselines file '{p}': '{backend}' must be a table of tables")
        for name, metrics in scen.items():
            if not isinstance(metrics, dict):
                raise ScenarioError(f"baselines file '{p}': '{backend}.{name}' must be a table")
            for m, v in metrics.items():
                where = f"baselines file '{p}': '{backend}.\"{name}\".{m}' = {v!r}"
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise BaselineError(f"{where}: expected a number")
                if not math.isfinite(v):
                    raise BaselineError(f"{where}: a threshold must be finite")
            out.setdefault(backend, {})[name] = {m: float(v) for m, v in metrics.items()}
    return out


def _fmt(v: float) -> str:
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.4g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.3e}"


def save_baselines(data: dict[str, dict[str, dict[str, float]]],
                   path: str | Path | None = None) -> Path:
    """Write ``data`` as TOML atomically (a sorted, commented, hand-diffable file)."""
    p = Path(path) if path is not None else DEFAULT_PATH
    lines = ["# Regression thresholds of `pendulab validate --check`, per backend and scenario.",
             "# Written by `pendulab validate --update-baselines` (measured value x margin, see",
             "# validation/baselines.py); edit by hand only to loosen a threshold on purpose.",
             ""]
    order = ["reference", "mujoco", "exudyn", "pymunk"]
    for backend in sorted(data, key=lambda b: (order.index(b) if b in order else 9, b)):
        for name in sorted(data[backend]):
            lines.append(f'[{backend}."{name}"]')
            for m in sorted(data[backend][name]):
                lines.append(f"{m} = {_fmt(data[backend][name][m])}")
            lines.append("")
    return write_text_atomic(p, "\n".join(lines))


def threshold_from(metric: str, value: float, n_omega: int = 0) -> float:
    """The threshold written for a measured ``value`` (see the module docstring)."""
    if not math.isfinite(value):
        return value
    if metric in COUNT_METRICS:
        return float(value + max(1, math.ceil(0.1 * n_omega)))
    if metric == "t_exceed":
        # the crossing moves by a sample or so where an error hovers near the threshold
        return float(0.9 * value)
    if metric in HIGHER_IS_BETTER:
        return float(value)
    return float(max(MARGIN * value, ABS_FLOOR.get(metric, ERROR_FLOOR)))


def _regressed(metric: str, value: float, threshold: float) -> bool:
    if math.isnan(value):
        return True
    if metric in HIGHER_IS_BETTER:
        return value < threshold
    return value > threshold


def check(measured: dict[tuple[str, str], dict[str, float]],
          baselines: dict[str, dict[str, dict[str, float]]], *, source: str = "baselines"
          ) -> list[Regression]:
    """The regressions of ``measured`` {(backend, scenario): metrics} against ``baselines``.

    Raises :class:`BaselineError` naming every (backend, scenario) pair and every gated,
    finitely measured metric that has no threshold: an uncovered run is not a pass.
    """
    regs: list[Regression] = []
    uncovered: list[str] = []
    for (backend, name), metrics in measured.items():
        base = baselines.get(backend, {}).get(name)
        if base is None:
            uncovered.append(f"{backend} / {name}")
            continue
        for m in sorted(metrics):
            if m in GATED and m not in base and math.isfinite(metrics[m]):
                uncovered.append(f"{backend} / {name} / {m}")
        for m, thr in base.items():
            if m in INFORMATIONAL:
                continue
            v = metrics.get(m, math.nan)
            if _regressed(m, v, thr):
                regs.append(Regression(backend, name, m, v, thr))
    if uncovered:
        shown = ", ".join(uncovered[:8]) + (f" and {len(uncovered) - 8} more"
                                            if len(uncovered) > 8 else "")
        raise BaselineError(f"{source}: no threshold for {shown} (run `pendulab validate "
                            "--update-baselines` to create them)")
    return regs


def update(measured: dict[tuple[str, str], dict[str, float]],
           baselines: dict[str, dict[str, dict[str, float]]],
           n_omega: dict[tuple[str, str], int] | None = None
           ) -> dict[str, dict[str, dict[str, float]]]:
    """A new baseline set: ``baselines`` with the measured pairs' thresholds replaced."""
    out = {b: {n: dict(m) for n, m in s.items()} for b, s in baselines.items()}
    for (backend, name), metrics in measured.items():
        k = (n_omega or {}).get((backend, name), 0)
        out.setdefault(backend, {})[name] = {
            m: threshold_from(m, v, k) for m, v in metrics.items()
            if m in GATED and math.isfinite(v)}
    return out
