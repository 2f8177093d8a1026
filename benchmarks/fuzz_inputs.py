"""Run N generated bad inputs (default 1000) through ``pendulab.cli.main`` and count how they
ended: ok (exit 0), refused (exit 2, one ``error:`` line naming the key), and the failures:
traceback, hang (past --limit seconds), unnamed (the error misses the key), bad_exit.

    .venv/bin/python benchmarks/fuzz_inputs.py [-n 1000] [--seed 0] [--limit 60]

Not part of the test suite (``tests/test_fuzz.py`` runs a few cases of each kind).
"""

from __future__ import annotations

import argparse
import collections
import os
import random
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
os.environ.setdefault("PENDULAB_PROGRESS", "0")
os.environ.setdefault("MUJOCO_GL", "egl")

from fuzz_inputs import KINDS, generate, run_case  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--limit", type=float, default=60.0, help="seconds before a case hangs")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    counts: collections.Counter[str] = collections.Counter()
    per_kind: collections.Counter[tuple[str, str]] = collections.Counter()
    failures = []
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.n):
            kind = sorted(KINDS)[i % len(KINDS)]
            case = generate(rng, Path(tmp), kind)
            verdict = run_case(case, args.limit)
            counts[verdict.outcome] += 1
            per_kind[(kind, verdict.outcome)] += 1
            if verdict.outcome not in ("ok", "refused"):
                failures.append(f"{verdict.outcome}: {verdict.detail}")
    for line in failures:
        print(line)
    print(f"{args.n} cases in {time.perf_counter() - start:.0f} s: " + ", ".join(
        f"{k} {counts[k]}" for k in ("ok", "refused", "traceback", "hang", "unnamed",
                                      "bad_exit")))
    for kind in sorted(KINDS):
        print(f"  {kind:9s} " + ", ".join(f"{o} {n}" for (k, o), n in sorted(per_kind.items())
                                          if k == kind))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
