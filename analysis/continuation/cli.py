"""``pendulab continuation SCENARIO --param KEY --range A:B [--backend B] [--period K]
[--second-param KEY2 --second-range C:D] [--diagram orbit_diagram.nc] [--workers N] [--resume]
-o DIR``:
branch.nc, bifurcations.json and continuation.png (with a second key also curves.nc and
curves.png: the located bifurcations continued from KEY2 = C to D), written whole or not at
all (staged output). Every accepted orbit of the branch goes to ``DIR/store`` as it is found
(:mod:`.store`); ``--resume`` continues a killed run from there without recomputing one. On an
engine the branch follows the reference's (:mod:`.engine_branch`), each finite-difference
monodromy's runs on ``--workers`` processes (:class:`.engine_runs.ProcessRuns`)."""

from __future__ import annotations

from pathlib import Path

from pendulab.errors import ScenarioError, UserError

__all__ = ["continuation_cli", "parse_range", "STORE"]

STORE = "store"
KINDS = ("fold", "period_doubling", "neimark_sacker")


def parse_range(text: str, flag: str = "--range") -> tuple[float, float]:
    """``A:B`` -> (A, B); a UserError names the flag and the value."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise UserError(f"{flag} = {text!r}: expected START:STOP, e.g. 8.0:8.3") from None
    if a == b:
        raise UserError(f"{flag} = {text!r}: START and STOP must differ")
    return a, b


def _checked_key(sc, flag: str, key: str, value: float) -> None:
    from .rig import scenario_value

    try:
        scenario_value(sc, key)
        sc.replace(**{key: value})
    except (AttributeError, TypeError, ValueError):
        raise UserError(f"{flag} = {key!r}: not a scalar scenario key") from None
    except ScenarioError as exc:
        raise UserError(f"{flag} = {key!r}: {exc}") from None


def _workers(value: int | None) -> int:
    """--workers: at least 1; default the usable CPUs, at most 9 (one monodromy's runs)."""
    import os

    if value is None:
        return max(1, min(9, len(os.sched_getaffinity(0))))
    if value < 1:
        raise UserError(f"--workers = {value}: must be >= 1")
    return int(value)


def continuation_cli(args) -> int:
    import xarray as xr

    from pendulab.output import staged_output
    from pendulab.progress import bar
    from pendulab.scenario import load_scenario, parse_overrides

    from .engine_branch import DEFAULT_SPACING
    from .output import branch_dataset, write_bifurcations
    from .plot import branch_plot
    from .rig import continue_rig, scenario_value
    from .store import BranchStore

    if args.period < 1:
        raise UserError(f"--period = {args.period}: must be >= 1")
    start, stop = parse_range(args.range)
    sc = load_scenario(args.scenario, parse_overrides(args.set))
    _checked_key(sc, "--param", args.param, start)
    key2 = getattr(args, "second_param", None)
    range2 = getattr(args, "second_range", None)
    if (key2 is None) != (range2 is None):
        raise UserError("--second-param and --second-range go together (got "
                        f"--second-param = {key2!r}, --second-range = {range2!r})")
    if key2 is not None:
        if key2 == args.param:
            raise UserError(f"--second-param = {key2!r}: must differ from --param")
        start2, stop2 = parse_range(range2, "--second-range")
        _checked_key(sc, "--second-param", key2, start2)
        _checked_key(sc, "--second-param", key2, stop2)
        sc = sc.replace(**{key2: start2})  # the branch, and each curve's start, at C
    workers = _workers(getattr(args, "workers", None))
    if args.backend != "reference":
        from ..system import system_for

        system_for(sc, args.backend)  # what the engine refuses, before any work
    diagram = None
    if args.diagram:
        try:
            diagram = xr.load_dataset(args.diagram, engine="h5netcdf")
        except (OSError, ValueError) as exc:
            raise UserError(f"--diagram = {args.diagram!r}: cannot read it ({exc})") from None

    lo, hi = min(start, stop), max(start, stop)
    progress = bar(hi - lo, f"continuation in {args.param}", unit=" (param)",
                   bar_format="{l_bar}{bar}| {postfix}")
    seed = min(max(scenario_value(sc, args.param), lo), hi)
    reached = [seed, seed]  # the branch runs down from the seed, then up

    def on_point(p: float) -> None:
        reached[0], reached[1] = max(lo, min(reached[0], p)), min(hi, max(reached[1], p))
        progress.update(reached[1] - reached[0] - progress.n)
        progress.set_postfix_str(f"{args.param} = {p:.6g}")

    outdir = Path(args.output)
    request = {"scenario_hash": sc.hash, "backend": args.backend, "param": args.param,
               "range": [start, stop], "period": args.period}
    if args.backend != "reference":
        request["engine_spacing"] = DEFAULT_SPACING
    store = BranchStore(outdir / STORE, request, resume=bool(getattr(args, "resume", False)))
    runner = None
    if args.backend != "reference" and workers > 1:
        from .engine_runs import ProcessRuns

        runner = ProcessRuns(sc, args.backend, args.param, workers=workers)
    try:
        run = continue_rig(sc, args.param, start, stop, period=args.period, on_point=on_point,
                           backend=args.backend, store=store, runner=runner)
    finally:
        progress.close()
        if runner is not None:
            runner.close()
    b = run.branch
    curves = None
    if key2 is not None:
        curves = _curves(run, sc, key2, start2, stop2, getattr(args, "follow", None))
    written = ["branch.nc", "bifurcations.json", "continuation.png"]
    with staged_output(outdir, keep=(STORE,)) as stage:
        ds = branch_dataset(run, scenario_name=sc.full_name, scenario_hash=sc.hash)
        ds.attrs["orbits_computed"] = store.written
        ds.to_netcdf(stage / "branch.nc", engine="h5netcdf")
        write_bifurcations(run, stage / "bifurcations.json")
        branch_plot(b, stage / "continuation.png", param=args.param, diagram=diagram,
                    title=f"{sc.full_name} ({args.backend}): period-{b.period} branch, "
                          f"{b.status}, {run.wall_s:.1f} s")
        if curves is not None:
            from .curve_output import curves_dataset, curves_plot

            curves_dataset(curves, key=args.param, key2=key2,
                           attrs={"scenario": sc.full_name, "backend": args.backend}
                           ).to_netcdf(stage / "curves.nc", engine="h5netcdf")
            curves_plot(curves, stage / "curves.png", key=args.param, key2=key2,
                        title=f"{sc.full_name} ({args.backend})")
            written += ["curves.nc", "curves.png"]
    for name in written:
        print(outdir / name)
    if run.resumed:
        print(f"resumed {run.resumed} stored orbits from {outdir / STORE}")
    for bif in b.bifurcations:
        print(f"{bif.kind} at {args.param} = {bif.p:.8f}: |mu| = "
              + ", ".join(f"{abs(m):.5f}" for m in bif.multipliers[:4]))
    print(f"status {b.status}; {b.p.size} orbits in {run.wall_s:.1f} s")
    return 0 if b.p.size else 1


def _curves(run, sc, key2: str, start2: float, stop2: float, follow: str | None):
    from pendulab.progress import bar

    from .rig_curves import continue_rig_curves

    kinds = None if follow in (None, "all") else (follow,)
    progress = bar(abs(stop2 - start2), f"bifurcation curves in {key2}", unit=" (param)",
                   bar_format="{l_bar}{bar}| {postfix}")

    def on_point(v: float) -> None:
        progress.update(min(abs(v - start2), abs(stop2 - start2)) - progress.n)
        progress.set_postfix_str(f"{key2} = {v:.6g}")

    try:
        curves = continue_rig_curves(run, sc, key2, start2, stop2, kinds=kinds,
                                     on_point=on_point)
    finally:
        progress.close()
    for c in curves:
        print(f"{c.kind} curve: {c.p1.size} points, {key2} {c.p2[0] if c.p2.size else '-'}"
              f" -> {c.p2[-1] if c.p2.size else '-'}, {c.status}")
    return curves
