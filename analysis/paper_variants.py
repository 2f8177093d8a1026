"""The paper's own model variants, to find out which (if any) reproduces its Fig. 9.

docs/errata.md lists where the paper's printed model departs from the derived one. Each departure
is available here without touching the reference kernel:

* ``"phase"``: the paper's eq. (6) uses X0'' = -omega^2 f0 sin(omega t), without the phase
  theta of X0 = f0 sin(omega t + theta). In the paper's model X0 and X0' enter nowhere else
  once the sliding speed is l1' at both pulleys (eq. 6 has only X0''; the l1 bound is the one
  exception, never reached in Fig. 9), so this variant is exactly the scenario overrides
  ``excitation.theta = 0`` with ``friction.cable_speed = "paper"``.
* ``"cable_speed"``: l1' as the sliding speed at both pulleys: ``friction.cable_speed =
  "paper"`` (a scenario key of the reference).
* ``"tension"``: the paper's tension at M, T_t0 = M g - m1 l1'' (instead of
  M (g + X0'' + l1'') - F_em), as the normal tension of the pulley friction. It needs its own
  right-hand side, :func:`rhs_paper_tension`: the generated equations with the quasi-static
  normal tension (T0n = M g - F_em) plus the -m1 l1'' term, which is linear in l1'' and moves
  into the l1 row of the mass matrix, scaled like that row's generalized force (the scale is
  read off the generated equations themselves: d b_0 / d F_em = s_0 P_2).
* The printed eq. (6) itself cannot be integrated as printed: its l2 row repeats the group
  m1 m2 (M X0'' (...)) and mixes terms of different units inside one bracket (T_R and T_t3 in
  N next to m1 m2 M X0'' in kg^3 m/s^2); the rows for l1, phi1, phi2 agree with the derived
  equations (docs/errata.md). It is therefore not offered.

:func:`variant_scenario` applies the scenario-level part; :func:`paper_point` is an orbit-diagram
point function (same outputs as :func:`.orbit_diagram.orbit_point`, stroboscopic part only)
that runs the ``"tension"`` right-hand side when asked.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numba import njit

from pendulab.integrator.rig import analysis_path, integrate_rig
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.generated.equations import pulley_tensions
from pendulab.models.linalg import lu_factor_inplace, lu_solve_inplace

from .orbit_diagram import OrbitContext, _period_of, _scenario_for
from .sweep import PointResult

__all__ = ["VARIANTS", "variant_scenario", "rhs_paper_tension", "paper_point"]

VARIANTS = ("phase", "cable_speed", "tension")


def variant_scenario(scenario, variants: tuple[str, ...]):
    """The scenario with the scenario-level overrides of ``variants`` applied."""
    unknown = set(variants) - set(VARIANTS)
    if unknown:
        raise ValueError(f"unknown paper variants {sorted(unknown)}; known: {VARIANTS}")
    over: dict[str, Any] = {}
    if "phase" in variants:
        over.update({"excitation.theta": 0.0, "friction.cable_speed": "paper"})
    if "cable_speed" in variants:
        over["friction.cable_speed"] = "paper"
    if "tension" in variants:
        over["friction.normal_tension"] = "quasi_static"  # T0n = M g, the -m1 l1'' is added
    return scenario.replace(**over) if over else scenario


@njit(cache=True, error_model="numpy")
def rhs_paper_tension(t, y, p, mode, dydt):
    """Spring rig with the friction normal tension T_t0 = M g - m1 l1'' (paper, sec. 3.3).

    ``p`` must be packed with ``friction.normal_tension = "quasi_static"`` (T0n = M g - F_em).
    """
    X0, X0d, X0dd = K.excitation(t, p)
    f1, f2, _, _ = K.friction_coefficients(y, X0d, p)
    A, b = K._eom(0, y, X0d, X0dd, 0.0, f1, f2, p, p[P.M])
    A1, b1 = K._eom(0, y, X0d, X0dd, 1.0, f1, f2, p, p[P.M])
    P1, Q1, P2, Q2 = pulley_tensions(y[2], y[4], X0d, f1, f2, p[P.D1], p[P.D2], p[P.CS])
    # Q_l1 = F_em - T_R with T_R = (P2 - 1) T0n + Q2: d b0 / d F_em = s0 P2 gives the row scale.
    s0 = (b1[0] - b[0]) / P2
    # T0n gains -m1 l1'': -T_R gains +(P2 - 1) m1 l1'', which moves to the left-hand side.
    A[0, 0] -= s0 * (P2 - 1.0) * p[P.M1]
    piv = np.empty(4, dtype=np.int64)
    if not lu_factor_inplace(A, 4, piv):
        for i in range(8):
            dydt[i] = np.nan
        return
    lu_solve_inplace(A, 4, piv, b)
    for i in range(4):
        dydt[i] = y[4 + i]
        dydt[4 + i] = b[i]
    for i in range(8, y.size):
        dydt[i] = 0.0


def paper_point(params: dict[str, Any], initial_state: np.ndarray | None,
                ctx: tuple[OrbitContext, tuple[str, ...]]) -> PointResult:
    """Orbit-diagram point of a paper variant: ``ctx = (OrbitContext, variants)``."""
    octx, variants = ctx
    start = time.perf_counter()
    sc = variant_scenario(_scenario_for(octx, params), variants)
    if sc.rig.connection != "spring" or not analysis_path(sc):
        raise ValueError("paper variants need the spring link, smooth friction, bilateral cable")
    periods, record_from = sc.sweep.periods, sc.sweep.record_from
    T = 2 * np.pi / sc.excitation.omega
    y = np.array(sc.initial_state()) if initial_state is None else np.array(initial_state[:8])
    t_eval = np.arange(1, periods + 1) * T
    run = integrate_rig(sc, t_eval, y, t0=0.0, land_on_eval=True, method="dopri5",
                        event_capacity=16, analysis=True,
                        rhs=rhs_paper_tension if "tension" in variants else None)
    m = run.t.size
    rec = run.y[record_from:m, :8]
    state = np.full((periods - record_from, 8), np.nan)
    state[: rec.shape[0]] = rec
    status = run.status
    done = status == "completed"
    attrs = {"status": status, "gap": not done, "periods_done": m,
             "period": _period_of(rec, octx.max_period) if done else -1,
             "variants": ",".join(variants), "wall_s": time.perf_counter() - start}
    final = run.y_final[:8].copy() if done else (None if initial_state is None
                                                 else np.array(initial_state[:8]))
    return PointResult(data={"l1": state[:, 0].copy(), "state": state}, attrs=attrs,
                       final_state=final, dims={"l1": ("sample",),
                                                "state": ("sample", "state_var")})
