"""Regularized Coulomb + viscous pulley-bearing friction (``friction.model = "coulomb_viscous"``).

Per pulley T_i = T_{i-1} + f_i T_N,i sqrt(2 (1 - cos alpha_i)) + d_i v_i with the signed
coefficient f_i = mu_i tanh(v_i / eps) (eps in m/s, the regularization width) and T_N,i the mean
of the two tensions; solved, T_i = [(2 + kappa_i) T_{i-1} + 2 d_i v_i] / (2 - kappa_i). The
sliding speeds are v1 = cs X0' + l1' (O1) and v2 = l1' (O2). :func:`tanh_coefficients` is the
compiled law the kernel (:func:`pendulab.models.kernel.friction_coefficients`) calls; the class
wraps it for engines, tests and documentation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from pendulab.models import parameters as P
from pendulab.models.rig_terms import tension_jump


@njit(cache=True, error_model="numpy")
def tanh_coefficients(v1, v2, p):
    """Signed coefficients f1, f2 (-) at sliding speeds v1, v2 (m/s) and df_i / dv_i (s/m)."""
    eps = p[P.EPS]
    t1 = math.tanh(v1 / eps)
    t2 = math.tanh(v2 / eps)
    mu1, mu2 = p[P.MU1], p[P.MU2]
    return mu1 * t1, mu2 * t2, mu1 * (1.0 - t1 * t1) / eps, mu2 * (1.0 - t2 * t2) / eps


@dataclass(frozen=True)
class CoulombViscous:
    """mu (-), d (N s/m) per pulley [O1, O2], eps (m/s), and the packed kernel vector."""

    mu: tuple[float, float]
    d: tuple[float, float]
    eps: float
    normal_tension: str
    cable_speed: str
    p: np.ndarray

    @classmethod
    def from_scenario(cls, sc) -> CoulombViscous:
        f = sc.friction
        packed_sc = sc if f.model == "coulomb_viscous" else sc.replace(
            **{"friction.model": "coulomb_viscous"})
        return cls(tuple(float(m) for m in f.mu), tuple(float(x) for x in f.d), float(f.eps),
                   f.normal_tension, f.cable_speed, P.pack(packed_sc).p)

    def coefficient(self, v, pulley: int = 2):
        """Signed friction coefficient mu_i tanh(v / eps) of pulley 1 or 2 at sliding speed v
        (m/s); engine-free numpy, works on arrays."""
        return self.mu[pulley - 1] * np.tanh(np.asarray(v, dtype=float) / self.eps)

    def coefficients(self, l1_dot: float, X0_dot: float) -> tuple[float, float]:
        """(f1, f2) of both pulleys from the compiled law, for l1' and X0' (m/s)."""
        f1, f2 = self._compiled(l1_dot, X0_dot)
        return f1, f2

    def tension_jump(self, phi1: float, l1_dot: float, X0_dot: float, T0: float) -> float:
        """T_R = T2 - T0 (N) across both pulleys for normal tension T0 (N), phi1 (rad)."""
        f1, f2 = self._compiled(l1_dot, X0_dot)
        return float(tension_jump(float(phi1), float(l1_dot), float(X0_dot), f1, f2,
                                  float(T0), self.p))

    def _compiled(self, l1_dot: float, X0_dot: float) -> tuple[float, float]:
        v1 = self.p[P.CS] * float(X0_dot) + float(l1_dot)
        f1, f2, _, _ = tanh_coefficients(v1, float(l1_dot), self.p)
        return f1, f2
