"""A fresh process's first reference run, with an empty and a warm numba cache; import times.

Every measurement is a new ``python`` subprocess. The cold run points ``NUMBA_CACHE_DIR`` at an
empty temporary folder (numba's user-provided cache locator comes first, also for the
``cache=True`` functions of an installed package, so nothing is read from ``__pycache__``); the
warm run reuses that folder. Printed: the process's elapsed time (s), the run's stored
``wall_time`` (s) and, by difference, what the process spent outside the integration (compiling,
loading the cache, importing, writing files).

    python benchmarks/cold_start.py [--scenario fig09_bifurcation:quick] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import xarray as xr

IMPORTS = ("pendulab", "pendulab.analysis.periods", "pendulab.analysis.system")


CPU = [0.0]
"""CPU seconds (user + system) of the last subprocess: on a shared machine elapsed time
includes waiting for a core, CPU time does not."""


def _elapsed(cmd: list[str], env: dict[str, str], cwd: Path) -> float:
    """Wall-clock seconds of one subprocess (its stdout/stderr discarded; a failure raises)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU[0] = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return elapsed


def first_run(scenario: str, cache_dir: Path, out: Path) -> tuple[float, float, float]:
    """(elapsed s of ``pendulab run scenario`` in a fresh process, its CPU s, its stored
    wall_time s)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PENDULAB_PROGRESS="0")
    cmd = [sys.executable, "-m", "pendulab.cli", "run", scenario, "-o", str(out)]
    elapsed = _elapsed(cmd, env, out.parent)
    with xr.open_dataset(out / "trajectory.nc") as ds:
        wall = float(ds.attrs["wall_time"])
    return elapsed, CPU[0], wall


def import_time(module: str, cache_dir: Path, repeat: int) -> float:
    """Best of ``repeat`` elapsed s of ``python -c "import module"`` (warm numba cache)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    cmd = [sys.executable, "-c", f"import {module}"]
    return min(_elapsed(cmd, env, cache_dir) for _ in range(repeat))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="fig09_bifurcation:quick",
                    help="reference scenario to run (default fig09_bifurcation:quick)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="warm runs and import timings, best of (default 3)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="pendulab-cold-") as tmp:
        root = Path(tmp)
        cache = root / "numba-cache"
        cache.mkdir()
        cold, cold_cpu, cold_wall = first_run(args.scenario, cache, root / "cold")
        n_files = sum(1 for _ in cache.rglob("*.nbc"))
        warm = [first_run(args.scenario, cache, root / f"warm{k}") for k in range(args.repeat)]
        warm_elapsed, warm_cpu, warm_wall = min(warm)
        baseline = _elapsed([sys.executable, "-c", "pass"], dict(os.environ), root)
        print(f"first `pendulab run {args.scenario}` in a fresh process (s):")
        print(f"  empty numba cache: {cold:7.2f} elapsed, {cold_cpu:7.2f} CPU, wall_time "
              f"{cold_wall:6.2f}, outside the integration {cold - cold_wall:7.2f} "
              f"({n_files} compiled files)")
        print(f"  warm numba cache:  {warm_elapsed:7.2f} elapsed, {warm_cpu:7.2f} CPU, wall_time "
              f"{warm_wall:6.2f}, outside the integration {warm_elapsed - warm_wall:7.2f} "
              f"(best of {args.repeat})")
        print(f"  cold - warm (what compiling costs): {cold - warm_elapsed:7.2f} elapsed, "
              f"{cold_cpu - warm_cpu:7.2f} CPU")
        print(f"imports with a warm cache (best of {args.repeat}; bare interpreter "
              f"{baseline:.2f} s):")
        for module in IMPORTS:
            print(f"  python -c 'import {module}': {import_time(module, cache, args.repeat):6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
