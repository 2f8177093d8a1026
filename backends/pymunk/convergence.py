"""Timestep study of the pymunk backend: error against the reference per timestep, observed order.

    python -m pendulab.backends.pymunk.convergence [scenario] [--richardson] [--dt 4e-5 2e-5 ...]

Chipmunk's semi-implicit Euler is first order, so halving the step halves the error until the
penalty cable's stretch floor (about M g / kc, 1.5e-7 m at kc = 1e8 N/m) is reached; with
``richardson = true`` the order is 2 down to the same floor. The error is the acceptance
metric: the largest world-position error of M, m1, m2 over the run (m).

The timesteps are the backend's ``TIMESTEPS``, the values :mod:`pendulab.validation.convergence`
refines over too.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field

from .backend import PymunkBackend

TIMESTEPS = PymunkBackend.TIMESTEPS

DEFAULT_SCENARIO = "engine_agreement:quick"


@dataclass
class TimestepStudy:
    """(timestep s, error m, wall time s, status) per run, and the fitted order."""

    scenario: str
    richardson: bool
    rows: list[tuple[float, float, float, str]] = field(default_factory=list)
    order: float = math.nan
    floor: float = math.nan
    floor_reached: bool = False

    @property
    def table(self) -> list[tuple[float, float]]:
        """The (dt, error) pairs (s, m), coarsest first."""
        return [(dt, err) for dt, err, _, _ in self.rows]

    def format(self) -> str:
        lines = [f"pymunk timestep study: {self.scenario}"
                 f"{' (richardson)' if self.richardson else ''}",
                 f"{'dt (s)':>10} {'error (m)':>11} {'local order':>11} {'wall (s)':>9}"]
        prev = None
        for dt, err, wall, status in self.rows:
            local = ("" if prev is None or not (err > 0 and prev[1] > 0)
                     else f"{math.log(prev[1] / err) / math.log(prev[0] / dt):.2f}")
            note = "" if status == "completed" else f"  {status}"
            lines.append(f"{dt:10.2e} {err:11.3e} {local:>11} {wall:9.2f}{note}")
            prev = (dt, err)
        lines.append(f"observed order {self.order:.3f}; smallest error {self.floor:.3e} m"
                     f"{' (floor reached)' if self.floor_reached else ''}")
        return "\n".join(lines)


def timestep_study(scenario: str = DEFAULT_SCENARIO, timesteps=TIMESTEPS, *,
                   richardson: bool = False, overrides: dict | None = None,
                   reference=None) -> TimestepStudy:
    """Run ``scenario`` on pymunk at each timestep (s) and compare with the reference.

    ``overrides`` (dotted scenario keys) apply to every run; ``reference`` is a reference
    Trajectory to reuse (else it is computed). The order is fitted by
    :func:`pendulab.validation.convergence.observed_order` over the points above the floor.
    """
    import pendulab
    from pendulab.validation.convergence import observed_order
    from pendulab.validation.metrics import compare


    base = pendulab.load_scenario(scenario, overrides=dict(overrides or {}))
    ref = reference if reference is not None else pendulab.simulate(base, backend="reference")
    study = TimestepStudy(base.full_name, richardson)
    backend = PymunkBackend()
    for dt in sorted((float(v) for v in timesteps), reverse=True):
        sc = base.replace(**{"backends.pymunk.timestep": dt,
                             "backends.pymunk.richardson": richardson})
        start = time.perf_counter()
        traj = backend.simulate(sc)
        wall = time.perf_counter() - start
        err = compare(traj, ref, base)["pos_max"]
        study.rows.append((dt, err, wall, str(traj.attrs["status"])))
    study.order, study.floor, study.floor_reached = observed_order(
        [r[0] for r in study.rows], [r[1] for r in study.rows])
    return study


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulab.backends.pymunk.convergence",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO)
    ap.add_argument("--dt", type=float, nargs="+", default=list(TIMESTEPS),
                    help="timesteps (s)")
    ap.add_argument("--richardson", action="store_true",
                    help="study the Richardson-extrapolated runs")
    args = ap.parse_args(argv)
    study = timestep_study(args.scenario, args.dt, richardson=args.richardson)
    print(study.format())
    return 0


if __name__ == "__main__":
    sys.exit(main())
