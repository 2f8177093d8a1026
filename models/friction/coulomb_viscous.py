"""Regularized Coulomb + viscous pulley-bearing friction (``friction.model = "coulomb_viscous"``).

Per pulley T_i = T_{i-1} + f_i T_N,i sqrt(2 (1 - cos alpha_i)) + d_i v_i with the signed
coefficient f_i = mu_i tanh(v_i / eps) (eps in m/s, the regularization width) and T_N,i the mean
of the two tensions; solved, T_i = [(2 + kappa_i) T_{i-1} + 2 d_i v_i] / (2 - kappa_i). The
sliding speeds are v1 = cs X0' + l1' (O1) and v2 = l1' (O2). The compiled kernel
(:func:`pendulab.models.kernel.friction_coefficients`,
:func:`~pendulab.models.kernel.friction_jump`)
is the implementation; this class only wraps it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pendulab.models import kernel as K
from pendulab.models import parameters as P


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
        """(f1, f2) of both pulleys from the kernel, for l1' and X0' (m/s)."""
        y = np.zeros(8)
        y[4] = l1_dot
        f1, f2, _, _ = K.friction_coefficients(y, float(X0_dot), self.p)
        return f1, f2

    def tension_jump(self, phi1: float, l1_dot: float, X0_dot: float, T0: float) -> float:
        """T_R = T2 - T0 (N) across both pulleys for normal tension T0 (N), phi1 (rad)."""
        return float(K.friction_jump(float(phi1), float(l1_dot), float(X0_dot), float(T0),
                                     self.p))
