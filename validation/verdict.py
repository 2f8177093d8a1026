"""One verdict per engine: PASS or FAIL against the checked-in baselines, with its worst
metric and the margin to its threshold.

The verdict reads the regression gate itself (:func:`.baselines.check`), one (backend, entry)
pair at a time, so that a pair without thresholds is reported as such instead of stopping the
others: an engine is

- ``FAIL`` when any of its entries regresses (a metric beyond its threshold);
- ``NO BASELINE`` when nothing regresses but an entry, or a gated metric of it, has no
  threshold (the gate would refuse the run: an uncovered run is not a pass);
- ``PASS`` when every entry is covered and within its thresholds.

The *margin* of a metric is how much of its threshold it uses: ``value / threshold`` for an
error (lower is better: 0.5 is half the allowed error, above 1 a regression) and
``threshold / value`` for a higher-is-better metric (``t_exceed``, ``coverage``,
``status_match``). The *worst metric* of an engine is its largest margin over its entries;
higher-is-better metrics count there only when they regress, since they sit at a fixed
margin when they hold (``t_exceed`` is 0.9 of the horizon by construction when the error
never crosses the threshold, ``coverage`` and ``status_match`` are 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pendulab.validation.baselines import GATED, Regression, check
from pendulab.validation.metrics import HIGHER_IS_BETTER, INFORMATIONAL

__all__ = ["PASS", "FAIL", "NO_BASELINE", "MetricMargin", "EntryVerdict", "EngineVerdict",
           "margin", "entry_verdict", "engine_verdicts", "verdict_line"]

PASS, FAIL, NO_BASELINE = "PASS", "FAIL", "NO BASELINE"


def margin(metric: str, value: float, threshold: float) -> float:
    """The share of ``threshold`` that ``value`` uses (see the module docstring); inf for a
    NaN value (a diverged or missing run), 0 for a zero error under a zero threshold."""
    if math.isnan(value):
        return math.inf
    if metric in HIGHER_IS_BETTER:
        return threshold / value if value > 0 else (0.0 if threshold <= 0 else math.inf)
    if threshold > 0:
        return value / threshold
    return 0.0 if value <= 0 else math.inf


@dataclass(frozen=True)
class MetricMargin:
    """One metric of one entry against its threshold (both in the metric's unit)."""

    entry: str
    metric: str
    value: float
    threshold: float

    @property
    def margin(self) -> float:
        return margin(self.metric, self.value, self.threshold)


@dataclass(frozen=True)
class EntryVerdict:
    """The verdict of one (backend, entry) pair; ``missing`` names what has no threshold."""

    backend: str
    entry: str
    status: str
    worst: MetricMargin | None = None
    regressions: tuple[Regression, ...] = ()
    missing: str = ""


@dataclass(frozen=True)
class EngineVerdict:
    """The verdict of one engine over all its entries (see the module docstring)."""

    backend: str
    status: str
    worst: MetricMargin | None
    entries: tuple[EntryVerdict, ...] = field(default_factory=tuple)

    @property
    def regressions(self) -> tuple[Regression, ...]:
        return tuple(r for e in self.entries for r in e.regressions)

    @property
    def uncovered(self) -> tuple[str, ...]:
        return tuple(f"{e.entry}{' / ' + e.missing if e.missing else ''}"
                     for e in self.entries if e.status == NO_BASELINE)


def _worst(candidates: list[MetricMargin]) -> MetricMargin | None:
    return max(candidates, key=lambda c: c.margin) if candidates else None


def entry_verdict(backend: str, entry: str, metrics: dict[str, float],
                  baselines: dict[str, dict[str, dict[str, float]]]) -> EntryVerdict:
    """The verdict of ``metrics`` measured for (``backend``, ``entry``)."""
    base = baselines.get(backend, {}).get(entry)
    if base is None:
        return EntryVerdict(backend, entry, NO_BASELINE)
    missing = sorted(m for m, v in metrics.items()
                     if m in GATED and m not in base and math.isfinite(v))
    # the covered metrics are still checked: a regression is a FAIL, thresholds missing or not
    covered = {m: v for m, v in metrics.items() if m not in missing}
    regs = check({(backend, entry): covered}, baselines)
    if missing and not regs:
        return EntryVerdict(backend, entry, NO_BASELINE, missing=", ".join(missing))
    if regs:
        worst = _worst([MetricMargin(entry, r.metric, r.value, r.threshold) for r in regs])
        return EntryVerdict(backend, entry, FAIL, worst, tuple(regs), ", ".join(missing))
    errors = [MetricMargin(entry, m, metrics[m], thr) for m, thr in base.items()
              if m in metrics and m not in INFORMATIONAL and m not in HIGHER_IS_BETTER]
    return EntryVerdict(backend, entry, PASS, _worst(errors))


def engine_verdicts(measured: dict[tuple[str, str], dict[str, float]],
                    baselines: dict[str, dict[str, dict[str, float]]],
                    backends: list[str] | None = None) -> dict[str, EngineVerdict]:
    """{backend: verdict} over ``measured`` {(backend, entry): metrics}, in the order of
    ``backends`` (default: as measured)."""
    by_backend: dict[str, list[EntryVerdict]] = {}
    for (b, entry), metrics in measured.items():
        by_backend.setdefault(b, []).append(entry_verdict(b, entry, metrics, baselines))
    order = [b for b in (backends or list(by_backend)) if b in by_backend]
    out = {}
    for b in order:
        entries = tuple(by_backend[b])
        statuses = {e.status for e in entries}
        status = FAIL if FAIL in statuses else NO_BASELINE if NO_BASELINE in statuses else PASS
        ranked = [e.worst for e in entries if e.worst is not None
                  and (status != FAIL or e.status == FAIL)]
        out[b] = EngineVerdict(b, status, _worst(ranked), entries)
    return out


def _short(v: EngineVerdict) -> str:
    if v.status == NO_BASELINE:
        return f"{v.backend} NO BASELINE ({len(v.uncovered)} of {len(v.entries)} entries)"
    if v.worst is None:
        return f"{v.backend} {v.status}"
    w = v.worst
    where = f", {w.entry}" if len(v.entries) > 1 else ""
    return f"{v.backend} {v.status} (worst {w.metric} {w.margin:.2g} of baseline{where})"


def verdict_line(verdicts: dict[str, EngineVerdict]) -> str:
    """One line for a terminal: ``verdict: mujoco PASS (worst pos_max 0.41 of baseline),
    exudyn PASS (...), ...`` (the entry of the worst metric named where an engine has
    several)."""
    if not verdicts:
        return "verdict: no engine was compared with the reference"
    return "verdict: " + ", ".join(_short(v) for v in verdicts.values())
