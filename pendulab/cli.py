"""The ``pendulab`` command line.

Every user error (bad scenario, unknown key, unreadable video, unsupported option...) prints
one ``error:`` line naming the field and the value and exits with code 2, leaving no partial
output behind (outputs are staged, see :mod:`pendulab.output`).
"""

from __future__ import annotations

import argparse
import os
import sys
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as dist_version
from pathlib import Path

from pendulab.errors import ScenarioError, UserError
from pendulab.scenario import did_you_mean, load_scenario, parse_overrides

EXIT_USER_ERROR = 2
#: the engines whose versions ``--version`` reports (distribution names)
ENGINE_DISTRIBUTIONS = ("mujoco", "exudyn", "pymunk")
#: the cameras of the MuJoCo rig (backends/mujoco/rig.xml)
CAMERAS = ("front", "wide", "pendulum", "coils")


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose usage errors are :class:`UserError`, reported like every other user
    error by :func:`main` (one line, exit 2) instead of argparse's usage block and exit."""

    def error(self, message: str):  # type: ignore[override]
        raise UserError(f"{self.prog}: {message} (see {self.prog} --help)")


def version_lines() -> list[str]:
    """``pendulab X.Y.Z`` and one ``<engine> <version>`` line per engine distribution."""
    import pendulab

    lines = [f"pendulab {pendulab.__version__}"]
    for dist in ENGINE_DISTRIBUTIONS:
        try:
            lines.append(f"{dist} {dist_version(dist)}")
        except PackageNotFoundError:
            lines.append(f"{dist} (not installed)")
    return lines


class _VersionAction(argparse.Action):
    """``--version``: the versions are read only when asked (argparse's own version action
    would need them when the parser is built)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="print pendulab's and the engines' versions and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print("\n".join(version_lines()))
        parser.exit()


def backend_names_arg(text: str) -> str:
    """``--backend``: one registered name or a comma list of them (``all`` where a command
    takes every engine); an unknown name is a user error with the closest names."""
    from pendulab.registry import backend_names

    known = backend_names()
    names = [n.strip() for n in text.split(",")]
    for name in names:
        if name != "all" and name not in known:
            raise UserError(f"backend '{name}': unknown (registered: {', '.join(known)})"
                            + did_you_mean(name, known))
    return ",".join(names)


def one_backend_arg(text: str) -> str:
    """``--backend`` of a command that runs one engine: one registered name."""
    names = backend_names_arg(text)
    if "," in names or names == "all":
        raise UserError(f"--backend '{text}': this command runs one backend (give one name)")
    return names


def _sweep_execution_args(p: argparse.ArgumentParser, resume: str) -> None:
    """--executor, --workers and --resume: the same for every command that runs a sweep."""
    p.add_argument("--executor", default="local", metavar="{local,serial,dask://HOST:PORT}",
                   help="where the sweep's points run: worker processes here (local), one "
                        "after another (serial) or a Dask scheduler (default local)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: the usable CPUs)")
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


def _progress(args) -> None:
    # PENDULAB_PROGRESS=0 hides the bars too; the flag only ever switches them off
    if getattr(args, "no_progress", False):
        from pendulab import progress

        progress.set_enabled(False)


def print_written(paths) -> None:
    """One ``wrote: PATH`` line per file a command wrote."""
    for path in paths:
        print(f"wrote: {path}")


def _files_under(path: Path) -> dict[Path, int]:
    if path.is_file():
        return {path: path.stat().st_mtime_ns}
    if not path.is_dir():
        return {}
    return {p: p.stat().st_mtime_ns for p in path.rglob("*") if p.is_file()}


def _print_changed(path: Path, before: dict[Path, int], limit: int = 12) -> None:
    """``wrote:`` lines for the files under ``path`` that are new or changed since
    ``before``; a long list (a sweep's point store) is cut to its first files and a count."""
    # the folder's own files first, then those of its sub-folders (a store's many points)
    changed = sorted((p for p, t in _files_under(path).items() if before.get(p) != t),
                     key=lambda p: (len(p.parts), p))
    print_written(changed[:limit])
    if len(changed) > limit:
        print(f"wrote: ... and {len(changed) - limit} more files under {path}")


# ---------------------------------------------------------------------------------------------


def cmd_run(args) -> int:
    from pendulab.output import staged_output
    from pendulab.studies import run_study

    if args.output:
        _output_dir(args.output)
    sc = _scenario(args)
    backends = args.backend.split(",")
    if "all" in backends:
        from pendulab.registry import backend_names

        backends = backend_names()
    outdir = Path(args.output or Path("out") / sc.name)
    # several backends: one folder each, so that no run overwrites another's files
    targets = {b: _output_dir(outdir / b if len(backends) > 1 else outdir) for b in backends}
    for backend, target in targets.items():
        with staged_output(target) as stage:
            paths = run_study(sc, backend, stage, csv=args.csv)
        print_written(target / Path(p).relative_to(stage) for p in paths)
    return 0


def cmd_list(args) -> int:
    import tomllib

    from pendulab.registry import backend_names, get_backend
    from pendulab.scenario import list_scenarios, resolve_path, variant_description

    print("scenarios:")
    for name in list_scenarios():
        try:
            sc = load_scenario(name)
        except ScenarioError as exc:
            print(f"  {name:36s} (invalid: {exc})")
            continue
        description = sc.description
        if sc.variant:
            path, _ = resolve_path(name)
            data = tomllib.loads(path.read_text())
            data.setdefault("name", sc.name)
            description = variant_description(data, sc.variant)
        print(f"  {name:36s} [{', '.join(sc.tags)}] {description}")
    print("backends:")
    for name in backend_names():
        try:
            b = get_backend(name)
            print(f"  {name:12s} {type(b).__doc__.splitlines()[0] if type(b).__doc__ else ''}")
        except Exception as exc:  # a broken third-party plugin must not break `list`
            print(f"  {name:12s} (unavailable: {type(exc).__name__}: {exc})")
    return 0


def _write_text(path: Path, text: str) -> None:
    try:
        path.write_text(text)
    except OSError as exc:
        raise UserError(f"--output '{path}': cannot be written ({exc.strerror})") from None


def cmd_show(args) -> int:
    from pendulab.scenario_toml import scenario_toml

    text = scenario_toml(_scenario(args))
    if args.output:
        out = Path(args.output)
        _write_text(out, text)
        print_written([out])
    else:
        sys.stdout.write(text)
    return 0


def cmd_new(args) -> int:
    from pendulab.scenario_toml import scenario_template

    base = args.base
    out = Path(args.output or f"{args.name}.toml")
    if out.exists() and not args.force:
        raise UserError(f"'{out}': exists (pass --force to overwrite it, or -o another path)")
    base_sc = load_scenario(base)
    if Path(base).exists():
        # a local base is named relative to the new file, as ``base =`` resolves it
        base = os.path.relpath(Path(base).resolve(), out.resolve().parent)
    _write_text(out, scenario_template(args.name, base, base_sc))
    try:
        load_scenario(out)  # a template that does not load is a bug: fail here, not later
    except BaseException:
        out.unlink()
        raise
    print_written([out])
    return 0


def _reporting_writes(run):
    """``run(args)`` followed by a ``wrote:`` line for each file it wrote under
    ``args.output`` (commands whose modules write a folder without listing it)."""

    def command(args) -> int:
        out = Path(args.output)
        before = _files_under(out)
        code = run(args)
        _print_changed(out, before)
        return code

    command.__doc__ = run.__doc__
    return command


def cmd_demo(args) -> int:
    from pendulab.demo import run_demo

    return run_demo(_output_dir(args.output), quick=args.quick)


def cmd_export_mjcf(args) -> int:
    from pendulab.backends.mujoco.rig import export_mjcf

    out = _output_file(args.output)
    sc = _scenario(args)
    export_mjcf(sc, out)
    print_written([out])
    return 0


def cmd_render(args) -> int:
    fps, size, seconds = _render_settings(args)
    _output_file(args.output)
    if args.backend == "pymunk":
        from pendulab.backends.pymunk.render import render_pymunk

        out = render_pymunk(_scenario(args), args.output, fps=fps, size=size, seconds=seconds)
        print_written([out.get("video", args.output)])
        return 0
    from pendulab.backends.mujoco.render import render_cli

    return render_cli(args)


def cmd_view(args) -> int:
    from pendulab.live_view import view

    status = view(_scenario(args), speed=args.speed)
    print(f"view: closed ({status})")
    return 0


def cmd_view3d(args) -> int:
    from pendulab.view3d import view3d_cli

    _output_file(args.output)
    print_written([view3d_cli(args)])
    return 0


def cmd_validate(args) -> int:
    from pendulab.validation.cli import validate_cli

    if args.report:
        _output_file(args.report)
    return validate_cli(args)


def cmd_sweep(args) -> int:
    from pendulab.analysis.cli import sweep_cli

    _output_dir(args.output)
    return sweep_cli(args)


def cmd_continuation(args) -> int:
    from pendulab.analysis.continuation.cli import continuation_cli

    return continuation_cli(args)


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


def _add_scenario(p: argparse.ArgumentParser, backend: str = "one") -> None:
    """The scenario argument, ``--set`` and (``backend`` = "one" or "list") ``--backend``."""
    p.add_argument("scenario", help="a scenario file or a bundled name, NAME:VARIANT allowed "
                                    "(pendulab list names them)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario key (repeatable; the value is TOML), e.g. "
                        "excitation.omega=8.1 or friction.mu=[0.01,0.01]")
    if backend == "one":
        p.add_argument("--backend", default="reference", type=one_backend_arg, metavar="NAME",
                       help="the backend to run on (pendulab list names them; default "
                            "reference)")
    elif backend == "list":
        p.add_argument("--backend", default="reference", type=backend_names_arg,
                       metavar="NAME[,NAME...]",
                       help="one backend, a comma list or 'all' (several: one sub-folder of "
                            "OUTPUT each; default reference)")


def _output(p: argparse.ArgumentParser, what: str, required: bool = True, **kw) -> None:
    p.add_argument("-o", "--output", required=required, metavar=kw.pop("metavar", "PATH"),
                   help=what, **kw)


def build_parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(prog="pendulab", description="Simulate, compare and study the double "
                        "variable-length pendulum rig on the reference ODE and three engines "
                        "('pendulab COMMAND --help' for a command's options).")
    ap.add_argument("--version", action=_VersionAction)
    ap.add_argument("--no-progress", action="store_true",
                    help="hide progress bars (also: environment PENDULAB_PROGRESS=0); "
                         "accepted before or after the command")
    # the global flags again on every command, so that they may follow it; SUPPRESS keeps a
    # flag given before the command from being reset by the command's default
    common = ArgumentParser(add_help=False)
    common.add_argument("--no-progress", action="store_true", default=argparse.SUPPRESS,
                        help="hide progress bars (also: environment PENDULAB_PROGRESS=0)")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND",
                            parser_class=ArgumentParser)

    def command(name: str, help: str, func) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help, description=help, parents=[common])
        p.set_defaults(func=func)
        return p

    p = command("run", "run a scenario: trajectory.nc and plots (or its figure study)", cmd_run)
    _add_scenario(p, backend="list")
    _output(p, "output folder (default out/<scenario name>)", required=False)
    p.add_argument("--csv", action="store_true",
                   help="also write trajectory.csv (time and state, SI units)")

    command("list", "list the bundled scenarios (with their variants) and the backends",
            cmd_list)

    p = command("show", "print a scenario's resolved parameters as TOML that 'pendulab run' "
                        "reads back", cmd_show)
    _add_scenario(p, backend="none")
    _output(p, "write the TOML to this file instead of standard output", required=False,
            metavar="FILE.toml")

    p = command("new", "write a commented scenario file that starts from another scenario",
                cmd_new)
    p.add_argument("name", help="the new scenario's name (the file is NAME.toml)")
    p.add_argument("--from", dest="base", default="fig09_bifurcation", metavar="SCENARIO",
                   help="the scenario it starts from: a bundled name or a file (default "
                        "fig09_bifurcation)")
    _output(p, "where to write it (default ./NAME.toml)", required=False, metavar="FILE.toml")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")

    p = command("demo", "the main job: default scenario on every backend, plots, report and "
                        "video in out/", _reporting_writes(cmd_demo))
    _output(p, "output folder (default out)", required=False, default="out", metavar="DIR")
    p.add_argument("--quick", action="store_true", help="shorter runs (for tests)")

    p = command("export-mjcf", "write the scenario's MuJoCo model (MJCF XML)", cmd_export_mjcf)
    _add_scenario(p, backend="none")
    _output(p, "the model file to write (.xml)", metavar="FILE.xml")

    p = command("render", "render a video of a scenario (MuJoCo off-screen; --backend pymunk "
                          "draws pymunk's scene with matplotlib)", cmd_render)
    _add_scenario(p)
    _output(p, "video file (.mp4)", metavar="FILE.mp4")
    p.add_argument("--fps", type=float, default=30.0,
                   help="frames per second of the video (default 30)")
    p.add_argument("--size", default="640x480", metavar="WxH",
                   help="frame size in pixels, both even, e.g. 640x480 (default)")
    p.add_argument("--seconds", type=float, default=None,
                   help="length of the video in s of simulated time (default: the scenario's "
                        "duration)")
    p.add_argument("--camera", default=None, choices=CAMERAS,
                   help="MuJoCo camera: front (default; the whole rig over the whole run, "
                        "perpendicular to the rig plane, the one --markers calibrates; in a "
                        "wide frame with close-ups of the pendulum and of M in its coils at "
                        "the right), wide (the whole rig in a three-quarter view from above), "
                        "pendulum (close-up of the slider and the pendulum), coils (close-up "
                        "of M in its coils); ignored by --backend pymunk, which always shows "
                        "the whole rig")
    p.add_argument("--markers", action="store_true",
                   help="draw the paper's coloured markers (green slider, red m1, blue m2) "
                        "and, with --camera front, write the calibration and the true marker "
                        "pixels next to the video for pendulab track")

    p = command("view", "open the rig in MuJoCo's interactive viewer with pendulab's forces "
                        "(slider or crank drive, solenoid, pulley friction); needs a display",
                cmd_view)
    _add_scenario(p, backend="none")
    p.add_argument("--speed", type=float, default=1.0, metavar="FACTOR",
                   help="simulated seconds per wall-clock second, in [0.01, 100] (default 1: "
                        "real time)")

    p = command("view3d", "write an interactive 3-D view (one self-contained HTML file with "
                          "play and a time slider) of one or several trajectories overlaid",
                cmd_view3d)
    p.add_argument("trajectories", nargs="*", metavar="TRAJECTORY.nc",
                   help="trajectory files written by 'pendulab run' (any backend), overlaid; "
                        "or none with --scenario")
    p.add_argument("--scenario", default=None, metavar="SCENARIO",
                   help="run this scenario (a file or a bundled name) on --backend and view "
                        "the runs instead of reading trajectory files")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="with --scenario: override a scenario key (repeatable; TOML value)")
    p.add_argument("--backend", default="reference", type=backend_names_arg,
                   metavar="NAME[,NAME...]",
                   help="with --scenario: one backend, a comma list or 'all', overlaid "
                        "(default reference)")
    p.add_argument("--fps", type=float, default=30.0,
                   help="animation frames per second of simulated time, in [1, 240] "
                        "(default 30)")
    _output(p, "the HTML file to write", metavar="FILE.html")

    p = command("validate", "compare engines with the reference (a table; --check against "
                            "the baselines)", cmd_validate)
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help="scenarios to compare on (default: the quick set)")
    p.add_argument("--backend", dest="backends", default="all", type=backend_names_arg,
                   metavar="NAME[,NAME...]",
                   help="engines to compare: one, a comma list or 'all' (default all)")
    # the old spelling, kept so that scripts written for it still work
    p.add_argument("--backends", dest="backends", type=backend_names_arg,
                   default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario key on every scenario (repeatable)")
    p.add_argument("--check", action="store_true",
                   help="exit 1 when a metric regressed past its baseline")
    p.add_argument("--update-baselines", action="store_true",
                   help="rewrite the baselines file with the measured values")
    _output(p, "write the HTML report here", required=False, dest="report",
            metavar="FILE.html")
    p.add_argument("--report", dest="report", default=argparse.SUPPRESS,
                   help=argparse.SUPPRESS)  # the old spelling
    p.add_argument("--baselines", default=None, metavar="FILE.toml",
                   help="baselines file (default: the checked-in one)")
    p.add_argument("--full", action="store_true", help="full (offline) studies")
    p.add_argument("--preset", default=None, metavar="NAME",
                   help="size of the orbit-diagram comparison: ci, standard, full or smoke "
                        "(default ci; standard with --full)")
    _sweep_execution_args(p, resume="continue the orbit diagrams' stores (recompute nothing "
                                    "finished)")
    p.add_argument("--store", default=None, metavar="DIR",
                   help="folder of the orbit diagrams' per-point stores (default "
                        "out/validate/orbit)")

    p = command("sweep", "orbit diagram (and Lyapunov exponents) over a parameter",
                _reporting_writes(cmd_sweep))
    _add_scenario(p)
    p.add_argument("--param", default=None, metavar="KEY",
                   help="the scenario key to sweep (default: the scenario's sweep.parameter)")
    p.add_argument("--values", default=None, metavar="START:STOP:NUM|V1,V2,...",
                   help="the swept values (in the key's unit): start:stop:num or a comma list "
                        "(default: the scenario's sweep.values)")
    p.add_argument("--param2", default=None, metavar="KEY",
                   help="a second key, swept on an outer grid (2-D sweep)")
    p.add_argument("--values2", default=None, metavar="START:STOP:NUM|V1,V2,...",
                   help="the second key's values, as --values")
    p.add_argument("--lyapunov", action="store_true",
                   help="also the largest Lyapunov exponents at every point (1/s)")
    _sweep_execution_args(p, resume="continue the sweep in OUTPUT/store")
    p.add_argument("--fresh", action="store_true",
                   help="fresh starts at every point instead of continuation")
    _output(p, "output folder", metavar="DIR")

    p = command("continuation", "continue a periodic orbit in a parameter: Floquet multipliers "
                "and bifurcations (fold, period doubling, Neimark-Sacker)",
                _reporting_writes(cmd_continuation))
    _add_scenario(p)
    p.add_argument("--param", required=True, metavar="KEY",
                   help="the scalar scenario key to continue in, e.g. excitation.omega")
    p.add_argument("--range", required=True, metavar="START:STOP",
                   help="the parameter range (in the key's unit), e.g. 8.0:8.3")
    p.add_argument("--period", type=int, default=1, metavar="K",
                   help="the orbit's period in forcing periods (default 1)")
    p.add_argument("--diagram", default=None, metavar="FILE",
                   help="an orbit_diagram.nc written by `pendulab sweep`, drawn under the branch")
    p.add_argument("--second-param", default=None, metavar="KEY2",
                   help="continue each located bifurcation in this second key as well "
                        "(curves.nc, curves.png), e.g. excitation.f0")
    p.add_argument("--second-range", default=None, metavar="C:D",
                   help="the second key's range: the branch is computed at KEY2 = C and the "
                        "curves run from C to D")
    p.add_argument("--follow", default="all", choices=("all", "fold", "period_doubling",
                                                       "neimark_sacker"),
                   help="which located bifurcations get a curve (default all)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="engines: processes for the runs of each finite-difference monodromy "
                        "(default: the usable CPUs, at most 9; 1: in this process)")
    p.add_argument("--resume", action="store_true",
                   help="continue the branch stored in OUTPUT/store by a killed run")
    _output(p, "output folder (branch.nc, bifurcations.json, the plot)")

    p = command("poincare", "Poincare / stroboscopic map and phase plane",
                _reporting_writes(cmd_poincare))
    _add_scenario(p)
    p.add_argument("--section", default="stroboscopic", metavar="stroboscopic|VAR=VALUE",
                   help="'stroboscopic' (once per forcing period, default) or a hyperplane "
                        "VAR=VALUE in the variable's unit, e.g. phi1=0")
    _output(p, "output folder", metavar="DIR")

    p = command("lyapunov", "Lyapunov spectrum (1/s) and Kaplan-Yorke dimension",
                _reporting_writes(cmd_lyapunov))
    _add_scenario(p)
    p.add_argument("--check-convergence", action="store_true",
                   help="rerun at other settings and flag exponents that move")
    _output(p, "output folder", metavar="DIR")

    p = command("track", "track coloured markers in a video", cmd_track)
    p.add_argument("video", help="the video file (.mp4)")
    p.add_argument("--markers", default=None, metavar="FILE.toml",
                   help="marker colours (default: the paper's)")
    p.add_argument("--calibration", default=None, metavar="FILE.toml",
                   help="camera calibration (render writes VIDEO.calibration.toml); without "
                        "it positions stay in pixels")
    p.add_argument("--l20", type=float, default=None, metavar="METRES",
                   help="rest length l20 of the m1-m2 link in m, to recover l2")
    _output(p, "tracks file (.nc)", metavar="FILE.nc")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run one command; a :class:`UserError` from anywhere below (a scenario key, an engine's
    refusal, a video, a sweep store, a render setting, a baselines file, a command-line
    argument) is one ``error:`` line and exit code 2. Anything else is a bug: a traceback."""
    try:
        args = build_parser().parse_args(argv)
        _progress(args)
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
