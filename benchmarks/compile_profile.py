"""What a fresh process compiles for one `pendulab run`, function by function (empty cache).

Runs ``pendulab run SCENARIO`` in this process with ``NUMBA_CACHE_DIR`` pointed at an empty
temporary folder (set before numba is imported) and records numba's ``numba:compile`` events:
per compiled function its inclusive CPU time (s, its callees' compiles included) and its own
CPU time (inclusive minus the compiles nested in it), sorted by own time. The sum of the own
times is what the run spends compiling. CPU time of this process (numba compiles in the
calling thread), so a shared machine's waiting for a core is not counted.

    python benchmarks/compile_profile.py [--scenario fig09_bifurcation:quick] [--top 30]
    python benchmarks/compile_profile.py --cli "continuation fig09_bifurcation:quick
        --param excitation.omega --range 8.0:8.01"

``--cli`` profiles any other entry point: the command line after ``pendulab`` (its output
folder, ``-o``, is added).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import tempfile
import time


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="fig09_bifurcation:quick")
    ap.add_argument("--top", type=int, default=30, help="functions listed (default 30)")
    ap.add_argument("--cli", default=None, metavar="ARGS",
                    help="profile `pendulab ARGS -o DIR` instead of `pendulab run SCENARIO`")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="pendulab-compile-") as tmp:
        # numba reads its cache folder when it is first imported: set it before
        os.environ["NUMBA_CACHE_DIR"] = os.path.join(tmp, "numba-cache")
        os.environ["PENDULAB_PROGRESS"] = "0"
        from numba.core import event

        from pendulab import cli

        stack: list[list] = []
        rows: list[tuple[str, float, float]] = []

        class Timer(event.Listener):
            def on_start(self, ev):
                stack.append([ev.data["dispatcher"].py_func.__qualname__, time.process_time(),
                              0.0, ev.data["dispatcher"].py_func.__module__])

            def on_end(self, ev):
                name, start, nested, module = stack.pop()
                total = time.process_time() - start
                if stack:
                    stack[-1][2] += total
                rows.append((f"{module}.{name}", total, total - nested))

        command = shlex.split(args.cli) if args.cli else ["run", args.scenario]
        cpu0 = time.process_time()
        with event.install_listener("numba:compile", Timer()):
            cli.main(command + ["-o", os.path.join(tmp, "run")])
        cpu = time.process_time() - cpu0
    own: dict[str, list[float]] = {}
    for name, total, self_s in rows:
        entry = own.setdefault(name, [0.0, 0.0, 0])
        entry[0] += self_s
        entry[1] = max(entry[1], total)
        entry[2] += 1
    ranked = sorted(own.items(), key=lambda kv: -kv[1][0])
    compile_s = sum(v[0] for v in own.values())
    print(f"`pendulab {shlex.join(command)}`, empty numba cache: {len(rows)} compilations of "
          f"{len(own)} functions, {compile_s:.1f} s compiling (process CPU {cpu:.1f} s)")
    print(f"{'own s':>7} {'incl s':>7} {'n':>3}  function")
    for name, (self_s, total, n) in ranked[:args.top]:
        print(f"{self_s:7.2f} {total:7.2f} {n:3d}  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
