"""A fresh process's first reference run, with an empty and a warm numba cache; import times.

Every measurement is a new ``python`` subprocess. The cold run points ``NUMBA_CACHE_DIR`` at an
empty temporary folder (numba's user-provided cache locator comes first, also for the
``cache=True`` functions of an installed package, so nothing is read from ``__pycache__``); the
warm run reuses that folder. Printed: the process's elapsed time (s), its CPU time (user +
system, s: on a shared machine elapsed time includes waiting for a core, CPU time does not),
the run's stored ``wall_time`` (s) and, by difference, what the process spent outside the
integration (compiling, loading the cache, importing, writing files). Cold minus warm CPU is
what compiling costs.

``--against PYTHON`` measures a second tree in the same command: PYTHON is the interpreter of
an environment where that tree is installed (e.g. a clone of the old commit with its own
``.venv``); the cold runs alternate between the two trees (``--repeat`` each), so both see the
same machine load.

    python benchmarks/cold_start.py [--scenario fig09_bifurcation:quick] [--repeat 3]
        [--against OLD_TREE/.venv/bin/python] [--no-imports]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import xarray as xr

IMPORTS = ("pendulab", "pendulab.analysis.periods", "pendulab.analysis.system")


@dataclass(frozen=True)
class Run:
    """One ``pendulab run`` subprocess: elapsed s, CPU s (user + system), stored wall_time s."""

    elapsed: float
    cpu: float
    wall: float


def _child(cmd: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float]:
    """(elapsed s, CPU s) of one subprocess (its output discarded; a failure raises)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return elapsed, cpu


def first_run(python: str, scenario: str, cache_dir: Path, out: Path) -> Run:
    """``pendulab run scenario`` in a fresh ``python`` process with ``cache_dir`` as numba's
    cache."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PENDULAB_PROGRESS="0")
    cmd = [python, "-m", "pendulab.cli", "run", scenario, "-o", str(out)]
    elapsed, cpu = _child(cmd, env, out.parent)
    with xr.open_dataset(out / "trajectory.nc") as ds:
        wall = float(ds.attrs["wall_time"])
    return Run(elapsed, cpu, wall)


def import_time(python: str, module: str, cache_dir: Path, repeat: int) -> float:
    """Best of ``repeat`` elapsed s of ``python -c "import module"`` (warm numba cache)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    cmd = [python, "-c", f"import {module}"]
    return min(_child(cmd, env, cache_dir)[0] for _ in range(repeat))


def _line(label: str, run: Run, note: str) -> str:
    return (f"  {label:<18} {run.elapsed:7.2f} elapsed, {run.cpu:7.2f} CPU, wall_time "
            f"{run.wall:6.2f}, outside the integration {run.elapsed - run.wall:7.2f} {note}")


def measure(trees: dict[str, str], scenario: str, repeat: int, root: Path) -> dict:
    """Per tree (label -> interpreter): its cold runs (alternating between the trees), the
    compiled files of its first cache, its best warm run, and that cache's folder."""
    caches = {label: [] for label in trees}
    cold: dict[str, list[Run]] = {label: [] for label in trees}
    for k in range(repeat):
        for i, (label, python) in enumerate(trees.items()):
            cache = root / f"cache-{i}-{k}"
            cache.mkdir()
            caches[label].append(cache)
            cold[label].append(first_run(python, scenario, cache, root / f"cold-{i}-{k}"))
    result = {}
    for i, (label, python) in enumerate(trees.items()):
        cache = caches[label][0]
        warm = min((first_run(python, scenario, cache, root / f"warm-{i}-{k}")
                    for k in range(repeat)), key=lambda r: r.cpu)
        result[label] = (cold[label], sum(1 for _ in cache.rglob("*.nbc")), warm, cache)
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="fig09_bifurcation:quick",
                    help="reference scenario to run (default fig09_bifurcation:quick)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="cold runs per tree, warm runs and import timings (best of; default 3)")
    ap.add_argument("--against", metavar="PYTHON", default=None,
                    help="the interpreter of a second tree's environment, measured alternately")
    ap.add_argument("--no-imports", action="store_true", help="skip the import timings")
    args = ap.parse_args(argv)
    trees = {"this tree": sys.executable}
    if args.against:
        trees["--against"] = args.against
    with tempfile.TemporaryDirectory(prefix="pendulab-cold-") as tmp:
        root = Path(tmp)
        result = measure(trees, args.scenario, args.repeat, root)
        baseline = _child([sys.executable, "-c", "pass"], dict(os.environ), root)[0]
        print(f"first `pendulab run {args.scenario}` in a fresh process (s; cold runs "
              f"alternating between trees, {args.repeat} each):")
        for label, (cold, n_files, warm, cache) in result.items():
            print(f"{label} ({trees[label]}):")
            for k, run in enumerate(cold):
                print(_line(f"empty cache #{k + 1}:", run, f"({n_files} compiled files)"
                            if k == 0 else ""))
            print(_line("warm cache:", warm, f"(best of {args.repeat})"))
            cpus = [r.cpu for r in cold]
            print(f"  compiling (cold - warm CPU): min {min(cpus) - warm.cpu:6.2f}, median "
                  f"{statistics.median(cpus) - warm.cpu:6.2f}")
            if not args.no_imports:
                print(f"  imports with a warm cache (best of {args.repeat}; bare interpreter "
                      f"{baseline:.2f} s):")
                for module in IMPORTS:
                    t = import_time(trees[label], module, cache, args.repeat)
                    print(f"    python -c 'import {module}': {t:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
