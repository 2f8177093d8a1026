"""Exact stick-slip (Karnopp-type) pulley-bearing friction, switched by events.

The sliding speeds are v1 = cs X0' + l1' over the fixed pulley O1 and v2 = l1' over the moving
pulley O2 (cs = 1 for ``cable_speed = "per_pulley"``, 0 for the paper's l1' at both). Each
bearing is in one of three states, held as bit flags in the integrator's mode
(:mod:`pendulab.models.kernel`):

- slip (+ or -): f_i = +-mu_i exactly (no regularization), constant within the mode; the mode
  ends when v_i crosses zero (event 4 / 5, located by Brent's method on the dense output);
- stick of O2 (``STICK2``): l1'' = 0 and l1' = 0 exactly, so l1 is exactly constant (the
  paper's "stick phase"); stick of O1 (``STICK1``): v1' = 0, i.e. M is at rest and
  l1'' = -cs X0''. The remaining rows of A q'' = b give the other accelerations, the
  frictionless l1 row the tension jump the bearing must supply, and the pulley law (linear-
  fractional in kappa) is inverted in closed form for the needed coefficient f_i. The stick ends
  (event) when |f_i| exceeds the static capacity mu_s,i = static_ratio * mu_i; the bearing then
  slips towards the unbalanced force.
- When both pulleys see the same speed (cable_speed "paper", or no slider motion) they stick
  and slip together; the load of a common stick is shared in proportion to the capacities
  (f_i = lam mu_s,i) and the stick holds while |lam| <= 1. With a moving slider and per-pulley
  speeds, only one bearing can stick at a time (both stuck would need X0' = 0); when the other
  one's speed reaches zero meanwhile, it either slips on in the new direction (the stuck one
  keeping its stick if it can) or takes the stick over.

At a zero crossing the next state is chosen by :func:`pendulab.models.kernel.ss_decide`: stick if
the static capacity holds, otherwise slip in the direction the forces push (checked against
the sign of dv_i/dt). No tanh anywhere: the adaptive integrator only sees smooth dynamics
within each mode, so its step size never collapses the way it does on a plain sgn.

The bilateral cable only (a unilateral cable with stick-slip is refused by the reference
backend). The Jacobian / variational equations of the reference are those of the smooth law and
do not apply to this model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pendulab.models import kernel as K
from pendulab.models import parameters as P


@dataclass(frozen=True)
class StickSlip:
    """Exact stick-slip law of both bearings: kinetic mu (-), static mu_s = static_ratio * mu,
    viscous d (N s/m) per pulley [O1, O2]."""

    mu: tuple[float, float]
    mu_static: tuple[float, float]
    d: tuple[float, float]
    cable_speed: str
    p: np.ndarray

    @classmethod
    def from_scenario(cls, scenario) -> StickSlip:
        f = scenario.friction
        sc = scenario if f.model == "stick_slip" else scenario.replace(
            **{"friction.model": "stick_slip"})
        mu = tuple(float(m) for m in f.mu)
        return cls(mu, tuple(f.static_ratio * m for m in mu), tuple(float(x) for x in f.d),
                   f.cable_speed, P.pack(sc).p)

    def slip_coefficient(self, v: float, pulley: int) -> float:
        """Signed kinetic coefficient of a slipping bearing (pulley 1 or 2) at speed v (m/s)."""
        return float(np.sign(v)) * self.mu[pulley - 1]

    def initial_mode(self, t: float, y) -> int:
        """The integrator mode (bit flags) of an initial state; y's stuck speed is zeroed."""
        y = np.ascontiguousarray(y, dtype=float)
        return int(K.ss_initial_mode(float(t), y, self.p))

    def state(self, t: float, y, mode: int) -> dict[str, object]:
        """Accelerations, tensions (N), coefficients and capacity margins in a mode."""
        y = np.ascontiguousarray(y, dtype=float)
        qdd, T0, T_R, Fem, f1, f2, m1, m2 = K.ss_state(float(t), y, self.p, int(mode))
        return {"qdd": qdd, "T0": T0, "T_R": T_R, "F_em": Fem, "f1": f1, "f2": f2,
                "margin1": m1, "margin2": m2}


def stick_intervals(t: np.ndarray, modes: np.ndarray, bit: int = K.STICK2
                    ) -> list[tuple[float, float]]:
    """(start, end) times (s) of the output samples whose mode holds ``bit``."""
    on = (np.asarray(modes) & bit) != 0
    out = []
    i = 0
    n = on.size
    while i < n:
        if on[i]:
            j = i
            while j + 1 < n and on[j + 1]:
                j += 1
            out.append((float(t[i]), float(t[j])))
            i = j + 1
        else:
            i += 1
    return out


def integrate_stick_slip(scenario, t_eval: np.ndarray, y0: np.ndarray, **opts):
    """Integrate a ``friction.model = "stick_slip"`` scenario on the compiled integrator.

    The initial mode follows from y0 (a bearing at rest starts stuck if its static capacity holds
    it). Returns the integrator's ``RigRun``; its ``modes`` carry the stick flags and
    its events (indices 4, 5) the switching times.
    """
    from pendulab.integrator.rig import full_state, integrate_rig
    from pendulab.models.parameters import pack

    packed = pack(scenario)
    t_eval = np.array(t_eval, dtype=float)  # writable, contiguous: the kernel's signature
    y0 = np.asarray(y0, dtype=float)
    y = full_state(packed, y0[:8]) if y0.size == 8 else y0.copy()
    t0 = float(t_eval[0])
    mode0 = int(opts.pop("mode0", -1))
    if mode0 < 0:
        mode0 = int(K.ss_initial_mode(t0, y, packed.p))
    return integrate_rig(scenario, t_eval, y, mode0=mode0, **opts)
