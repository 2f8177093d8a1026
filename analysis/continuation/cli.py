"""``pendulab continuation SCENARIO --param KEY --range A:B [--backend B] [--period K]
[--diagram orbit_diagram.nc] -o DIR``: branch.nc, bifurcations.json and continuation.png,
written whole or not at all (staged output)."""

from __future__ import annotations

from pathlib import Path

from pendulab.errors import ScenarioError, UserError

__all__ = ["continuation_cli", "parse_range"]


def parse_range(text: str) -> tuple[float, float]:
    """``A:B`` -> (A, B); a UserError names --range and the value."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise UserError(f"--range = {text!r}: expected START:STOP, e.g. 8.0:8.3") from None
    if a == b:
        raise UserError(f"--range = {text!r}: START and STOP must differ")
    return a, b


def continuation_cli(args) -> int:
    import xarray as xr

    from pendulab.output import staged_output
    from pendulab.progress import bar
    from pendulab.scenario import load_scenario, parse_overrides

    from .output import branch_dataset, write_bifurcations
    from .plot import branch_plot
    from .rig import continue_rig, scenario_value

    if args.backend != "reference":
        raise UserError(f"--backend = {args.backend!r}: continuation runs on the reference "
                        "only for now (engines need finite-difference monodromies)")
    if args.period < 1:
        raise UserError(f"--period = {args.period}: must be >= 1")
    start, stop = parse_range(args.range)
    sc = load_scenario(args.scenario, parse_overrides(args.set))
    try:
        scenario_value(sc, args.param)
        sc.replace(**{args.param: start})
    except (AttributeError, TypeError, ValueError):
        raise UserError(f"--param = {args.param!r}: not a scalar scenario key") from None
    except ScenarioError as exc:
        raise UserError(f"--param = {args.param!r}: {exc}") from None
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

    try:
        run = continue_rig(sc, args.param, start, stop, period=args.period, on_point=on_point)
    finally:
        progress.close()
    b = run.branch
    outdir = Path(args.output)
    with staged_output(outdir) as stage:
        ds = branch_dataset(run, scenario_name=sc.full_name, scenario_hash=sc.hash)
        ds.to_netcdf(stage / "branch.nc", engine="h5netcdf")
        write_bifurcations(run, stage / "bifurcations.json")
        branch_plot(b, stage / "continuation.png", param=args.param, diagram=diagram,
                    title=f"{sc.full_name}: period-{b.period} branch, {b.status}, "
                          f"{run.wall_s:.1f} s")
    for name in ("branch.nc", "bifurcations.json", "continuation.png"):
        print(outdir / name)
    for bif in b.bifurcations:
        print(f"{bif.kind} at {args.param} = {bif.p:.8f}: |mu| = "
              + ", ".join(f"{abs(m):.5f}" for m in bif.multipliers[:4]))
    print(f"status {b.status}; {b.p.size} orbits in {run.wall_s:.1f} s")
    return 0 if b.p.size else 1
