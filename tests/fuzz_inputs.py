"""Generated bad inputs for the command line, and the verdict on how a command met one.

Shared by the fuzz tests (``tests/test_fuzz.py``, a few cases per kind) and the standalone run
``benchmarks/fuzz_inputs.py`` (1000 cases). A case is an argv for :func:`pendulab.cli.main`
and the key its error must name (None: any one ``error:`` line). Every case ends with exit 0
(a result) or exit 2 with exactly one ``error:`` line naming the key, never a traceback and
never past its budget. Runs that a case may start are bounded (short runs,
``simulation.max_wall_time``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import random
import signal
import time
import typing
from dataclasses import dataclass
from pathlib import Path

from pendulab.scenario import Scenario

#: values a hostile but fair user types after ``KEY=``
BAD_VALUES = ("nan", "inf", "-inf", "1e30", "-1e30", "5e-324", "0", "-1", "1e308", "1e-300",
              "100000000000000000000000000000", "0.5", "2", "'text'", "''", "[1, 2]",
              "[nan, 1]", "[]", "{a = 1}", "true", "false", '"a\\u0000b"', "1e12", "-0.0",
              "[[1, 2], [3]]", "3.7")
#: the leaf keys of a scenario (sections walked), e.g. ``rig.m1``, ``sweep.values.num``
_SKIP = {"source", "variant", "backends", "options"}


def scenario_keys(cls: type = Scenario, prefix: str = "") -> list[str]:
    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in _SKIP:
            continue
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(hints[f.name]):
            out += scenario_keys(hints[f.name], key + ".")
        else:
            out.append(key)
    return out


#: keys whose valid values make a run long or large; fuzzed with ``show`` only
_SHOW_ONLY = {"simulation.t_start", "simulation.t_end", "simulation.dt_output",
              "simulation.max_wall_time", "simulation.max_steps", "simulation.integrator",
              "simulation.horizon", "study.kind", "lyapunov.transient"}
ENGINE_OPTIONS = {
    "reference": ("first_step", "max_step", "land_on_eval", "bogus"),
    "mujoco": ("timestep", "tolerance", "iterations", "solref", "solimp", "integrator",
               "tracking_frequency"),
    "exudyn": ("timestep", "solver", "spectral_radius", "cable_stiffness", "cable_damping",
               "regularization_force", "link_cable_damping_ratio"),
    "pymunk": ("timestep", "cable_stiffness", "cable_damping", "iterations", "richardson"),
}
STUDY_OPTIONS = {
    "fig05_solenoid_force": ("points", "currents", "distances", "turns", "x_range",
                             "magnet_outer_diameters", "compare_exact", "bogus"),
    "fig07_crank_kinematics": ("periods", "samples", "geometry", "bogus"),
    "fig08_friction:quick": ("key", "values", "labels", "variable", "bogus"),
}
#: a short, bounded run: every run a case starts ends within seconds
BOUNDED = ["--set", "simulation.t_end=0.2", "--set", "simulation.max_wall_time=5"]


@dataclass(frozen=True)
class Case:
    argv: tuple[str, ...]
    key: str | None  # the key (or flag) its error must name


def _override(rng: random.Random) -> str:
    return rng.choice(BAD_VALUES)


def override_case(rng: random.Random, out: Path) -> Case:
    key = rng.choice(scenario_keys() + ["rig.bogus", "base", "variants.quick.x", "source",
                                        "variant", "backends.mujoko.timestep", "a..b"])
    value = _override(rng)
    if key in _SHOW_ONLY or rng.random() < 0.5:
        return Case(("show", "conservative", "--set", f"{key}={value}"), key)
    return Case(("--no-progress", "run", "conservative:quick", "--set", f"{key}={value}",
                 *BOUNDED, "-o", str(out)), key)


def engine_case(rng: random.Random, out: Path) -> Case:
    engine = rng.choice(sorted(ENGINE_OPTIONS))
    option = rng.choice(ENGINE_OPTIONS[engine])
    key = f"backends.{engine}.{option}"
    return Case(("--no-progress", "run", "conservative:quick", "--backend", engine,
                 "--set", f"{key}={_override(rng)}", "--set", "simulation.t_end=0.02",
                 "--set", "simulation.max_wall_time=5", "-o", str(out)), key)


def study_case(rng: random.Random, out: Path) -> Case:
    scenario = rng.choice(sorted(STUDY_OPTIONS))
    key = f"study.options.{rng.choice(STUDY_OPTIONS[scenario])}"
    return Case(("show", scenario, "--set", f"{key}={_override(rng)}"), key)


def _toml_value(rng: random.Random, depth: int = 0) -> str:
    pick = rng.random()
    if pick < 0.6 or depth > 1:
        return rng.choice(BAD_VALUES)
    if pick < 0.8:
        return "[" + ", ".join(_toml_value(rng, depth + 1) for _ in range(rng.randint(0, 3))) + "]"
    return "{" + ", ".join(f"k{i} = {_toml_value(rng, depth + 1)}"
                           for i in range(rng.randint(0, 2))) + "}"


def file_case(rng: random.Random, folder: Path) -> Case:
    """A scenario file: random sections and keys with bad values, or bytes that are no TOML."""
    keys = scenario_keys() + ["bogus", "rig.bogus", "base", "variants.v.rig.M"]
    lines = []
    chosen = None
    for _ in range(rng.randint(1, 4)):
        key = rng.choice(keys)
        chosen = chosen or key
        lines.append(f"{key} = {_toml_value(rng)}")
    text = "\n".join(lines) + "\n"
    if rng.random() < 0.1:
        text = rng.choice(["[rig\nM = ", "\xff\xfe", "a = 1\na = 2\n", "base = 3\n"])
        chosen = None
    path = folder.parent / f"case{rng.randrange(10**9)}.toml"
    path.write_bytes(text.encode("utf-8", "surrogateescape") if text != "\xff\xfe"
                     else b"\xff\xfe")
    return Case(("show", str(path)), None if chosen is None or len(lines) > 1 else chosen)


def cli_case(rng: random.Random, out: Path) -> Case:
    """A command with a bad argument; analysis commands get a few periods only."""
    short = ["--set", "sweep.periods=3", "--set", "sweep.record_from=1"]
    existing_file = str(out.parent / "existing_file")
    Path(existing_file).write_text("x")
    bad_out = rng.choice([existing_file, "/proc/x/y", f"{existing_file}/sub", str(out)])
    number = rng.choice(["nan", "inf", "-1", "0", "1e9", "abc", "", "1e-300"])
    choices = [
        ("render", ("render", "conservative:quick", "--backend", "pymunk", "--fps", number,
                    "-o", f"{out}.mp4"), "--fps"),
        ("render", ("render", "conservative:quick", "--backend", "pymunk", "--size",
                    rng.choice(["0x0", "100000x100000", "17x17", "x", "640x", "-2x4"]),
                    "-o", f"{out}.mp4"), "--size"),
        ("render", ("render", "conservative:quick", "--seconds", number, "-o", f"{out}.mp4"),
         None),
        ("poincare", ("poincare", "fig10_poincare_quasiperiodic:quick", *short, "--section",
                      rng.choice(["phi1=nan", "phi1=inf", "phi9=0", "phi1", "=", "phi1=x"]),
                      "-o", str(out)), "--section"),
        ("sweep", ("sweep", "fig09_bifurcation:quick", *short, "--values",
                   rng.choice(["a:b", "1:2", "1:2:nan", "1:2:-3", "1:2:1e12", ",", "nan"]),
                   "-o", str(out)), None),
        ("run", ("run", "conservative:quick", *BOUNDED, "-o", bad_out), None),
        ("export-mjcf", ("export-mjcf", "conservative", "-o", bad_out), None),
        ("track", ("track", existing_file, "-o", f"{out}.nc"), None),
        ("validate", ("validate", "conservative:quick", "--report", "/proc/r.html"), None),
        ("lyapunov", ("lyapunov", "conservative:quick", "--set",
                      f"lyapunov.rtol={number}", "-o", str(out)), "lyapunov.rtol"),
        ("any", (rng.choice(["run", "show", "sweep", "render", "bogus"]),
                 rng.choice(["--frobnicate", "-o", "--set", "--set=a"])), None),
    ]
    _, argv, key = rng.choice(choices)
    return Case(("--no-progress", *argv), key)


KINDS = {"override": override_case, "engine": engine_case, "study": study_case,
         "file": file_case, "cli": cli_case}


def generate(rng: random.Random, folder: Path, kind: str | None = None) -> Case:
    kind = kind or rng.choice(sorted(KINDS))
    return KINDS[kind](rng, folder / f"out{rng.randrange(10**9)}")


class Hang(Exception):
    """A case ran past its time limit."""


@dataclass(frozen=True)
class Verdict:
    outcome: str  # "ok" (exit 0), "refused" (exit 2, one error line), or what went wrong
    detail: str
    seconds: float


def run_case(case: Case, limit_s: float = 60.0) -> Verdict:
    """Run ``case`` in this process; classify how it ended."""
    from pendulab.cli import main

    def alarm(signum, frame):
        raise Hang

    err = io.StringIO()
    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, limit_s)
    start = time.perf_counter()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(list(case.argv))
    except Hang:
        return Verdict("hang", " ".join(case.argv), time.perf_counter() - start)
    except SystemExit as exc:  # --help and the like
        code = exc.code if isinstance(exc.code, int) else 2
    except BaseException as exc:  # noqa: BLE001 - the point is to see every escape
        return Verdict("traceback", f"{type(exc).__name__}: {exc} <- {' '.join(case.argv)}",
                       time.perf_counter() - start)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    seconds = time.perf_counter() - start
    lines = [ln for ln in err.getvalue().splitlines() if ln.startswith("error:")]
    if code == 0:
        return Verdict("ok", "", seconds)
    if code == 2 and len(lines) == 1:
        if case.key is not None and case.key.split(".")[0] not in lines[0]:
            return Verdict("unnamed", f"{lines[0]} <- {' '.join(case.argv)}", seconds)
        return Verdict("refused", lines[0], seconds)
    return Verdict("bad_exit", f"exit {code}, {len(lines)} error lines <- "
                   f"{' '.join(case.argv)}", seconds)
