"""What one omega-period of the engine orbit-diagram comparison costs per engine, and what
the presets cost from that.

Per backend (accurate options, engine_agreement at omega = 8.125 rad/s, started on the
reference's attractor as the comparison starts it): one warm-up run (model build, imports),
then ``--periods`` forcing periods timed as wall and CPU seconds of this process. CPU time is
printed because on a shared machine wall time measures the neighbours too. From the CPU cost
per omega-period: the work of each preset (omegas x 2 passes x periods) per engine, the
projected wall time on ``--cores`` local cores (every chain busy) and of ``full`` on
``--workers`` cluster workers (its engine chains run side by side, so the longest chain
bounds it).

    python benchmarks/orbit_cost.py [--periods 20] [--cores 2] [--workers 100]
"""

from __future__ import annotations

import argparse
import math
import time

import pendulab
from pendulab.analysis.system import system_for
from pendulab.validation.orbit_presets import PRESETS
from pendulab.validation.settings import validation_overrides

OMEGA = 8.125


def _cost(backend: str, periods: int, start) -> tuple[float, float]:
    """(wall s, CPU s) per forcing period of ``backend``."""
    sc = pendulab.load_scenario("engine_agreement", {"excitation.omega": OMEGA})
    if backend != "reference":
        sc = sc.replace(**validation_overrides(backend))
    system_for(sc, backend, start).step(1)  # warm-up: imports, model build, caches
    system = system_for(sc, backend, start)
    w0, c0 = time.perf_counter(), time.process_time()
    system.step(periods)
    if system.status != "completed":
        raise RuntimeError(f"{backend}: {system.status}")
    return (time.perf_counter() - w0) / periods, (time.process_time() - c0) / periods


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--periods", type=int, default=20)
    ap.add_argument("--backends", default="reference,mujoco,exudyn,pymunk")
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--workers", type=int, default=100)
    a = ap.parse_args()
    truth = pendulab.load_scenario("engine_agreement", {"excitation.omega": OMEGA})
    ref = system_for(truth, "reference")
    ref.step(400)
    start = ref.state
    T = 2 * math.pi / OMEGA
    cpu: dict[str, float] = {}
    print(f"{'backend':10s} {'wall s/period':>14s} {'CPU s/period':>13s} {'sim s per CPU s':>16s}")
    for b in a.backends.split(","):
        wall, c = _cost(b, a.periods, start)
        cpu[b] = c
        print(f"{b:10s} {wall:14.4f} {c:13.4f} {T / c:16.1f}")
    engines = [b for b in cpu if b != "reference"]
    if not engines:  # the presets' cost is the engines'; the reference's per period is above
        return
    print(f"\nper preset (CPU s = omegas x 2 passes x periods x CPU s/period; wall on "
          f"{a.cores} cores = all engines' CPU s / {a.cores})")
    for name, st in PRESETS.items():
        work = {b: st.num * 2 * st.periods * cpu[b] for b in engines}
        total = sum(work.values())
        line = ", ".join(f"{b} {work[b] / 3600:.2f} h" for b in engines)
        print(f"{name:9s} {st.num:4d} omegas x {st.periods:5d} periods: {line}; "
              f"{a.cores} cores {total / a.cores / 3600:.2f} h")
        if st.chunk:
            chain = max(st.chunk_size * st.periods * cpu[b] for b in engines)
            n_chains = len(engines) * 2 * math.ceil(st.num / st.chunk_size)
            ref_pass = st.num * st.periods * cpu.get("reference", 0.0)
            on_n = max(total / a.workers, chain) + ref_pass
            print(f"{'':9s} {n_chains} engine chains, the longest {chain / 3600:.2f} h; the "
                  f"reference's pass first {ref_pass / 3600:.2f} h; on {a.workers} workers "
                  f"about {on_n / 3600:.2f} h")


if __name__ == "__main__":
    main()
