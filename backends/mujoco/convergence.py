"""Timestep refinement study of the MuJoCo backend (RK4): observed order and the cable floor.

The cable's constraint time constant is held fixed while the timestep shrinks, so the
integration error (RK4: order 4) falls until it meets the error that the cable's finite
stiffness makes on its own (the "cable-stiffness floor": the run converges to a slightly
elastic cable, not to the inextensible reference). Two errors per timestep, both the largest
world-position error of M, m1 and m2 over the run (m):

- ``error``: against the reference (rtol = atol = 1e-12): order 4, then the floor;
- ``self_error``: against the finest MuJoCo run: the integration error alone.

With ``solref_timeconst=None`` the time constant follows the backend's default, 5 timesteps,
and the floor moves with it: the error against the reference then falls as tc^2 ~ dt^2 (the
cable's stretch), which is what refining the default settings buys.

Run ``python -m pendulab.backends.mujoco.convergence`` to print the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import pendulab
from pendulab.scenario import Scenario
from pendulab.trajectory import position_error

from .backend import MujocoBackend
from .options import TIMESTEPS

#: fixed cable time constant (s) of the study: 2 x the coarsest step (MuJoCo's clamp)
SOLREF_TIMECONST = 5e-4


@dataclass(frozen=True)
class StudyRow:
    """One timestep of the study: dt (s), errors (m), observed orders, wall time (s)."""

    dt: float
    error: float
    self_error: float
    order: float
    self_order: float
    wall_time: float


def _order(e_coarse: float, e_fine: float, dt_coarse: float, dt_fine: float) -> float:
    if not (e_coarse > 0 and e_fine > 0):
        return float("nan")
    return math.log(e_coarse / e_fine) / math.log(dt_coarse / dt_fine)


def timestep_study(scenario: Scenario | str = "engine_agreement:quick",
                   timesteps: tuple[float, ...] = TIMESTEPS,
                   solref_timeconst: float | None = SOLREF_TIMECONST,
                   reference=None) -> dict:
    """Run the study; returns ``{"rows": [StudyRow...], "floor": m, "solref_timeconst": s,
    "scenario": name}``. ``floor`` is the finest run's error against the reference.

    ``reference`` (a Trajectory) skips the reference run when given.
    """
    sc = pendulab.load_scenario(scenario) if isinstance(scenario, str) else scenario
    if reference is None:
        reference = pendulab.simulate(sc, backend="reference")
    dts = sorted(timesteps, reverse=True)
    if solref_timeconst is not None and 2.0 * dts[0] > solref_timeconst * (1 + 1e-12):
        raise ValueError(f"coarsest timestep {dts[0]:g} s exceeds solref_timeconst / 2 = "
                         f"{solref_timeconst / 2:g} s (MuJoCo would clamp the time constant)")
    runs = []
    backend = MujocoBackend()
    for dt in dts:
        opts = {"timestep": dt, "integrator": "RK4", "solref": [solref_timeconst or 0.0, 1.0]}
        runs.append(backend.simulate(sc.replace(**{f"backends.mujoco.{k}": v
                                                   for k, v in opts.items()})))
    finest = runs[-1]
    errs = [position_error(r, reference) for r in runs]
    self_errs = [position_error(r, finest) for r in runs]
    rows = []
    for i, dt in enumerate(dts):
        o = _order(errs[i - 1], errs[i], dts[i - 1], dt) if i else float("nan")
        so = (_order(self_errs[i - 1], self_errs[i], dts[i - 1], dt)
              if 0 < i < len(dts) - 1 else float("nan"))
        rows.append(StudyRow(dt, errs[i], self_errs[i], o, so, float(runs[i].attrs["wall_time"])))
    return {"rows": rows, "floor": errs[-1], "solref_timeconst": solref_timeconst,
            "scenario": sc.full_name,
            "cable_stretch": float(np.max(np.abs(finest["cable_stretch"].values)))}


def format_study(study: dict) -> str:
    """The study as a text table with the floor stated."""
    tc = study["solref_timeconst"]
    tc_text = f"{tc:g} s (fixed)" if tc else "5 timesteps (the default, refined with dt)"
    lines = [f"MuJoCo RK4 timestep study, {study['scenario']}, cable solref time constant "
             f"{tc_text}",
             f"{'dt (s)':>10} {'err vs ref (m)':>15} {'order':>6} {'err vs finest (m)':>18} "
             f"{'order':>6} {'wall (s)':>9}"]
    for r in study["rows"]:
        lines.append(f"{r.dt:10.4g} {r.error:15.3e} {r.order:6.2f} {r.self_error:18.3e} "
                     f"{r.self_order:6.2f} {r.wall_time:9.2f}")
    lines.append(f"cable-stiffness floor: {study['floor']:.2e} m (finest run against the "
                 f"reference; largest cable stretch {study['cable_stretch']:.2e} m)")
    return "\n".join(lines)


#: timesteps of the study at the default (5 dt) cable time constant (s)
TIED_TIMESTEPS = (2e-4, 1e-4, 5e-5, 2.5e-5)


def main() -> int:
    import pendulab

    sc = pendulab.load_scenario("engine_agreement:quick")
    ref = pendulab.simulate(sc, backend="reference")
    print(format_study(timestep_study(sc, reference=ref)))
    print()
    print(format_study(timestep_study(sc, TIED_TIMESTEPS, None, reference=ref)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
