"""The ``pendulab`` command line.

Every user error (bad scenario, unknown key, unreadable video, unsupported option...) prints
one ``error:`` line naming the field and the value and exits with code 2, leaving no partial
output behind (outputs are staged, see :mod:`pendulab.output`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pendulab.errors import ScenarioError, UserError
from pendulab.scenario import load_scenario, parse_overrides

EXIT_USER_ERROR = 2


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose usage errors are :class:`UserError`, reported like every other user
    error by :func:`main` (one line, exit 2) instead of argparse's usage block and exit."""

    def error(self, message: str):  # type: ignore[override]
        raise UserError(f"{self.prog}: {message} (see {self.prog} --help)")


def _sweep_execution_args(p: argparse.ArgumentParser, resume: str) -> None:
    """--executor, --workers and --resume: the same for every command that runs a sweep."""
    p.add_argument("--executor", default="local", help="local | serial | dask://HOST:PORT")
    p.add_argument("--workers", type=int, default=None, help="local worker processes")
    p.add_argument("--resume", action="store_true", help=resume)


def _scenario(args) -> object:
    return load_scenario(args.scenario, parse_overrides(args.set))


def _output_dir(path: str | Path) -> Path:
    """A command's output folder, checked before any work (not a file, writable parent)."""
    from pendulab.output import check_output_dir

    return check_output_dir(path)


def _output_file(path: str | Path) -> Path:
    """A command's output file, checked before any work (not a folder, writable parent)."""
    from pendulab.output import check_output_file

    return check_output_file(path)


#: render limits: frame rate (1/s), frame side (px) and frames of one video
MIN_FPS, MAX_FPS = 1.0, 240.0
MAX_SIDE = 4096
MAX_FRAMES = 200_000


def _render_settings(args) -> tuple[float, tuple[int, int], float | None]:
    """--fps, --size and --seconds checked (finite, in range, a video that fits in memory)."""
    import math

    fps = args.fps
    if not (math.isfinite(fps) and MIN_FPS <= fps <= MAX_FPS):
        raise UserError(f"--fps {fps!r}: must lie in [{MIN_FPS:g}, {MAX_FPS:g}] frames per "
                        "second")
    try:
        w, h = (int(v) for v in str(args.size).lower().split("x"))
    except ValueError:
        raise UserError(f"--size {args.size!r}: expected WIDTHxHEIGHT in px, e.g. "
                        "640x480") from None
    if not (16 <= w <= MAX_SIDE and 16 <= h <= MAX_SIDE and w % 2 == 0 and h % 2 == 0):
        raise UserError(f"--size {args.size!r}: width and height must be even and lie in "
                        f"[16, {MAX_SIDE}] px")
    seconds = args.seconds
    if seconds is not None and not (math.isfinite(seconds) and 0 < seconds
                                    and seconds * fps <= MAX_FRAMES):
        raise UserError(f"--seconds {seconds!r}: must be > 0 with --seconds x --fps <= "
                        f"{MAX_FRAMES} frames")
    return fps, (w, h), seconds


def _progress(enabled: bool) -> None:
    from pendulab import progress

    progress.set_enabled(enabled)


# ---------------------------------------------------------------------------------------------


def cmd_run(args) -> int:
    from pendulab.output import staged_output
    from pendulab.studies import run_study

    if args.output:
        _output_dir(args.output)
    sc = _scenario(args)
    outdir = _output_dir(args.output or Path("out") / sc.name)
    with staged_output(outdir) as stage:
        paths = run_study(sc, args.backend, stage, csv=args.csv)
    for p in paths:
        print(outdir / Path(p).relative_to(stage))
    return 0


def cmd_list(args) -> int:
    from pendulab.registry import backend_names
    from pendulab.scenario import list_scenarios

    print("scenarios:")
    for name in list_scenarios():
        try:
            sc = load_scenario(name)
            print(f"  {name:36s} [{', '.join(sc.tags)}] {sc.description}")
        except ScenarioError as exc:
            print(f"  {name:36s} (invalid: {exc})")
    print("backends:")
    from pendulab.registry import get_backend

    for name in backend_names():
        try:
            b = get_backend(name)
            print(f"  {name:12s} {type(b).__doc__.splitlines()[0] if type(b).__doc__ else ''}")
        except Exception as exc:  # a broken third-party plugin must not break `list`
            print(f"  {name:12s} (unavailable: {type(exc).__name__}: {exc})")
    return 0


def cmd_show(args) -> int:
    import json

    sc = _scenario(args)
    d = sc.to_dict()
    d["hash"] = sc.hash
    print(json.dumps(d, indent=2, default=str))
    return 0


def cmd_demo(args) -> int:
    from pendulab.demo import run_demo

    return run_demo(_output_dir(args.output), quick=args.quick)


def cmd_export_mjcf(args) -> int:
    from pendulab.backends.mujoco.rig import export_mjcf

    out = _output_file(args.output)
    sc = _scenario(args)
    export_mjcf(sc, out)
    print(out)
    return 0


def cmd_render(args) -> int:
    fps, size, seconds = _render_settings(args)
    _output_file(args.output)
    if args.backend == "pymunk":
        from pendulab.backends.pymunk.render import render_pymunk

        out = render_pymunk(_scenario(args), args.output, fps=fps, size=size, seconds=seconds)
        print(out.get("video", args.output))
        return 0
    from pendulab.backends.mujoco.render import render_cli

    return render_cli(args)


def cmd_validate(args) -> int:
    from pendulab.validation.cli import validate_cli

    if args.report:
        _output_file(args.report)
    return validate_cli(args)


def cmd_sweep(args) -> int:
    from pendulab.analysis.cli import sweep_cli

    _output_dir(args.output)
    return sweep_cli(args)


def cmd_poincare(args) -> int:
    from pendulab.analysis.cli import poincare_cli

    _output_dir(args.output)
    return poincare_cli(args)


def cmd_lyapunov(args) -> int:
    from pendulab.analysis.cli import lyapunov_cli

    _output_dir(args.output)
    return lyapunov_cli(args)


def cmd_track(args) -> int:
    from pendulab.vision.cli import track_cli

    _output_file(args.output)
    return track_cli(args)


# ---------------------------------------------------------------------------------------------


def _add_scenario(p: argparse.ArgumentParser, backend: bool = True) -> None:
    p.add_argument("scenario", help="scenario file or bundled name (name:variant allowed)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario key (repeatable), e.g. excitation.omega=8.1")
    if backend:
        p.add_argument("--backend", default="reference", help="backend name (pendulab list)")


def build_parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(prog="pendulab", description=__doc__.splitlines()[0])
    ap.add_argument("--no-progress", action="store_true", help="hide progress bars")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="run a scenario: trajectory.nc and plots")
    _add_scenario(p)
    p.add_argument("-o", "--output", help="output folder (default out/<scenario>)")
    p.add_argument("--csv", action="store_true", help="also write trajectory.csv")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("list", help="list scenarios and backends")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("show", help="print a scenario's resolved parameters")
    _add_scenario(p, backend=False)
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("demo", help="the main job: default scenario on every backend, "
                                    "plots, report and video in out/")
    p.add_argument("-o", "--output", default="out")
    p.add_argument("--quick", action="store_true", help="shorter runs (for tests)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("export-mjcf", help="write the scenario's MuJoCo model")
    _add_scenario(p, backend=False)
    p.add_argument("-o", "--output", required=True)
    p.set_defaults(func=cmd_export_mjcf)

    p = sub.add_parser("render", help="render a video of a scenario (MuJoCo off-screen; "
                                      "--backend pymunk draws pymunk's scene with matplotlib)")
    _add_scenario(p)
    p.add_argument("-o", "--output", required=True, help="video file (.mp4)")
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--size", default="640x480")
    p.add_argument("--seconds", type=float, default=None)
    p.add_argument("--camera", default=None)
    p.add_argument("--markers", action="store_true", help="draw the paper's coloured markers")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("validate", help="compare engines with the reference")
    p.add_argument("scenarios", nargs="*", help="scenarios (default: the quick set)")
    p.add_argument("--backends", default="all")
    p.add_argument("--set", action="append", metavar="KEY=VALUE")
    p.add_argument("--check", action="store_true", help="exit 1 when a metric regressed")
    p.add_argument("--update-baselines", action="store_true")
    p.add_argument("--report", default=None, help="write an HTML report here")
    p.add_argument("--baselines", default=None, help="baselines file (default: checked-in)")
    p.add_argument("--full", action="store_true", help="full (offline) studies")
    _sweep_execution_args(p, resume="continue the orbit diagrams' stores (recompute nothing "
                                    "finished)")
    p.add_argument("--store", default=None,
                   help="folder of the orbit diagrams' per-point stores (default "
                        "out/validate/orbit)")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("sweep", help="orbit diagram (and Lyapunov exponents) over a parameter")
    _add_scenario(p)
    p.add_argument("--param", default=None)
    p.add_argument("--values", default=None, help="start:stop:num or a comma list")
    p.add_argument("--param2", default=None)
    p.add_argument("--values2", default=None)
    p.add_argument("--lyapunov", action="store_true")
    _sweep_execution_args(p, resume="continue the sweep in OUTPUT/store")
    p.add_argument("--fresh", action="store_true", help="fresh starts instead of continuation")
    p.add_argument("-o", "--output", required=True)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("poincare", help="Poincare / stroboscopic map and phase plane")
    _add_scenario(p)
    p.add_argument("--section", default="stroboscopic",
                   help="'stroboscopic' or a hyperplane 'VAR=VALUE' e.g. phi1=0")
    p.add_argument("-o", "--output", required=True)
    p.set_defaults(func=cmd_poincare)

    p = sub.add_parser("lyapunov", help="Lyapunov spectrum and Kaplan-Yorke dimension")
    _add_scenario(p)
    p.add_argument("--check-convergence", action="store_true")
    p.add_argument("-o", "--output", required=True)
    p.set_defaults(func=cmd_lyapunov)

    p = sub.add_parser("track", help="track coloured markers in a video")
    p.add_argument("video")
    p.add_argument("--markers", default=None)
    p.add_argument("--calibration", default=None)
    p.add_argument("--l20", type=float, default=None)
    p.add_argument("-o", "--output", required=True)
    p.set_defaults(func=cmd_track)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run one command; a :class:`UserError` from anywhere below (a scenario key, an engine's
    refusal, a video, a sweep store, a render setting, a baselines file, a command-line
    argument) is one ``error:`` line and exit code 2. Anything else is a bug: a traceback."""
    try:
        args = build_parser().parse_args(argv)
        _progress(not args.no_progress)
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
