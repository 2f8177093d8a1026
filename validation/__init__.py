"""Engines against the reference: metrics, horizons, refinement studies, orbit-diagram
agreement, checked-in baselines (the regression gate) and the HTML report.

    from pendulab.validation import run_validation, write_report
    res = run_validation(["engine_agreement:quick"], "all", {})
    write_report(res, "out/report.html")
"""

from __future__ import annotations

__all__ = ["run_validation", "write_report", "QUICK_SET", "FULL_SET"]


def __getattr__(name: str):
    # lazy: `import pendulab.validation.metrics` must not pull matplotlib in
    if name in ("run_validation", "QUICK_SET", "FULL_SET"):
        from pendulab.validation import suite

        return getattr(suite, name)
    if name == "write_report":
        from pendulab.validation.report import write_report

        return write_report
    raise AttributeError(name)
