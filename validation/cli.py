"""``pendulab validate [ENTRY ...] [--backends all] [--set k=v] [--check] [--update-baselines]
[--report out/report.html] [--baselines FILE] [--full] [--preset ci|standard|full|smoke]
[--executor local|serial|dask://HOST:PORT] [--workers N] [--store DIR] [--resume]``.

Prints the agreement table; ``--check`` compares with the baselines and exits 1 with a table of
what regressed (0 when everything is within its threshold); ``--update-baselines`` rewrites the
baselines file (after the check, if both are given); ``--report`` writes the HTML report.

The orbit-diagram comparison (``orbit:<scenario>``, sized by ``--preset``, see
:mod:`.orbit_presets`) runs as two sweeps (the reference's passes, then every engine's chains
at once), on ``--executor`` with ``--workers`` local processes (as in ``pendulab sweep``), each
into its own per-point store below ``--store`` (default :data:`ORBIT_STORE`). A run
recomputes them (validation measures the code as it is now); ``--resume`` continues the
stores of the same request instead, so an interrupted ``--preset full`` run picks up where it
stopped and recomputes no finished omega.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from pendulab.validation.suite import OrbitExecution, ValidationResults, fmt, run_validation

__all__ = ["ORBIT_STORE", "validate_cli", "print_table", "print_regressions"]

ORBIT_STORE = "out/validate/orbit"

TABLE = ("pos_max", "pos_rms", "cable_drift", "tension_max", "energy_max", "t_exceed",
         "wall_time")


def print_table(res: ValidationResults, out=None) -> None:
    out = out or sys.stdout
    for name, why in res.skipped.items():
        print(f"note: backend '{name}' skipped ({why})", file=out)
    if res.scenarios:
        head = f"{'scenario':36s} {'backend':10s} {'horizon':>8s} " + " ".join(
            f"{c:>11s}" for c in TABLE) + "  status"
        print(head, file=out)
        for sr in res.scenarios:
            for b, run in sr.runs.items():
                st = run.traj.attrs.get("status") if run.traj is not None else "-"
                row = f"{sr.name:36s} {b:10s} {sr.horizon.t_end:8.3g} " + " ".join(
                    f"{fmt(run.metrics.get(c, float('nan'))):>11s}" for c in TABLE)
                print(row + f"  {st}" + (f"  ({run.note})" if run.note else ""), file=out)
    for st in res.convergence:
        pts = ", ".join(f"{p.value:.3g}:{fmt(p.error)}" for p in st.points)
        print(f"convergence {st.scenario} {st.backend:10s} {st.key}: order {fmt(st.order)}, "
              f"floor {fmt(st.floor)} m{' (reached)' if st.floor_reached else ''}"
              f"{'; ' + st.note if st.note else ''}  [{pts}]", file=out)
    for oc in res.orbits:
        m = oc.metrics()
        bad = ", ".join(f"{w:.3f}" for w in oc.disagreeing_omegas())
        print(f"orbit {oc.scenario} {oc.backend:10s} {oc.settings.name} {oc.omegas.size} omegas "
              f"x 2 passes x {oc.settings.periods} periods: agree "
              f"{int(np.count_nonzero(oc.omega_verdicts == 'agree'))}, chaotic-both "
              f"{int(np.count_nonzero(oc.omega_verdicts == 'chaotic-both'))}, disagree "
              f"{int(m['orbit_disagree'])}{' (' + bad + ')' if bad else ''}; without period 1 "
              f"over 8.0-8.2 {fmt(m['orbit_period_one_missing'])}; set distance median "
              f"{fmt(m['orbit_distance_median'])} m, max {fmt(m['orbit_distance_max'])} m; "
              f"period mismatches {int(m['orbit_period_mismatch'])}, gap mismatches "
              f"{int(m['orbit_gap_mismatch'])}, wall {oc.wall_ref:.1f} s (reference) "
              f"{oc.wall_eng:.1f} s ({oc.backend}){_stored_note(oc)}", file=out)
    for cc in res.continuation:
        m = cc.metrics()
        print(f"continuation {cc.scenario} {cc.backend:10s}: loss of stability at omega "
              f"{cc.param:.6f} (reference {cc.reference.located:.6f} rad/s; error "
              f"{fmt(m['bif_param_error'])} rad/s), leading multipliers off by "
              f"{fmt(m['bif_multiplier_error'])}, {cc.runs} engine runs, wall {cc.wall_s:.1f} s"
              + (f"  ({cc.note})" if cc.note else ""), file=out)
    print(f"validation wall time {res.wall_time:.1f} s", file=out)


def _stored_note(oc) -> str:
    n = oc.eng.n_stored if oc.eng is not None else 0
    return (f"; {n} of {2 * oc.omegas.size} points from the store ({oc.backend})" if n
            else "")


def print_regressions(regs, out=None) -> None:
    out = out or sys.stdout
    print("REGRESSED:", file=out)
    print(f"  {'backend':10s} {'scenario':40s} {'metric':24s} {'value':>11s} "
          f"{'threshold':>11s}", file=out)
    for r in regs:
        print(f"  {r.backend:10s} {r.scenario:40s} {r.metric:24s} {fmt(r.value):>11s} "
              f"{r.direction} {fmt(r.threshold):>8s}", file=out)


def validate_cli(args) -> int:
    from pendulab.analysis.sweep import executor_kind
    from pendulab.scenario import parse_overrides
    from pendulab.validation import baselines as B
    from pendulab.validation.orbit_presets import preset_named

    overrides = parse_overrides(getattr(args, "set", None))
    path = getattr(args, "baselines", None)
    checking = bool(getattr(args, "check", False))
    # read (and so validate) the baselines before the minutes of running, not after
    baselines = B.load_baselines(path) if checking else None
    executor = getattr(args, "executor", None) or "local"
    executor_kind(executor)  # a bad name is refused before any work (exit 2)
    execution = OrbitExecution(executor, getattr(args, "workers", None),
                               getattr(args, "store", None) or ORBIT_STORE,
                               bool(getattr(args, "resume", False)))
    preset = getattr(args, "preset", None)
    settings = preset_named(preset) if preset else None  # a bad name: exit 2, before work
    res = run_validation(getattr(args, "scenarios", None) or None,
                         getattr(args, "backends", "all") or "all", overrides,
                         bool(getattr(args, "full", False)), orbit_settings=settings,
                         orbit_execution=execution)
    print_table(res)
    code = 0
    if checking:
        regs = B.check(res.measured(), baselines,
                       source=f"baselines file '{path or B.DEFAULT_PATH}'")
        if regs:
            print_regressions(regs)
            code = 1
        else:
            print("check: every metric within its baseline")
    if getattr(args, "update_baselines", False):
        data = B.update(res.measured(), B.load_baselines(path) if path is None or
                        Path(path).exists() else {}, res.orbit_grid_sizes())
        print(f"wrote: {B.save_baselines(data, path)}")
    report = getattr(args, "report", None)
    if report:
        from pendulab.validation.report import scenario_views, view_file_name, write_report

        out = write_report(res, report, baselines=path, views=True)
        for name in scenario_views(res):
            print(f"wrote: {out.parent / view_file_name(out, name)}")
        print(f"wrote: {out}")
    return code
