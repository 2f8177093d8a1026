"""LuGre pulley-bearing friction (``friction.model = "lugre"``): one bristle state per pulley.

Law (dimensionless, it multiplies the normal tension as mu does in the Coulomb law):

    z_i' = v_i - sigma0 |v_i| z_i / g(v_i),    g(v) = mu + (mu_s - mu) exp(-(v / v_s)^2)
    f_i  = sigma0 z_i + sigma1 exp(-(v_i / v_s)^2) z_i'

z_i (m) is the bristle deflection at the cable, sigma0 (1/m) the stiffness per unit normal
force, sigma1 (s/m) the bristle damping, mu_s = static_ratio mu, v_s the Stribeck speed (m/s).
In steady sliding z = g(v) sgn(v) / sigma0 and f = g(v) sgn(v): the Coulomb law (plus the
Stribeck dip) at high sliding speed. The viscous part d_i v_i stays in the pulley law.

The bristle damping is faded out above the Stribeck speed (Canudas de Wit et al. 1995): a
constant sigma1 would add f ~ sigma1 v while the bristle loads after a start or a reversal at
speed v, kappa beyond the pulley law's pole at 2 for sigma1 v > 1.4.

Parameterization (why not the textbook sigma0 ~ 1e5 1/m): the bristle relaxes at the rate
sigma0 |v| / g = |v| / z_ps in sliding, with z_ps = mu_s / sigma0 the presliding displacement
(the deflection at which the static capacity is reached). With sigma0 = 1e4 and mu = 0.01,
z_ps = 1 um and the relaxation rate at the Fig. 8 speeds (0.7 m/s) is 7e5 1/s: hopeless for an
explicit integrator. This project chooses the presliding displacement as the physical input,
z_ps = 1e-5 m (10 um of cable travel over the pulley before gross sliding: bearing presliding
plus the cable's own compliance at friction forces of 0.1-1 N), so sigma0 = mu_s / z_ps, and
sigma1 from a damping ratio zeta of the presliding mode (bristle stiffness sigma0 N acting on
the l1 inertia m): sigma1 = 2 zeta sqrt(sigma0 m / N), zeta = 0.3
(:func:`presliding_parameters`). At mu = 0.01 that is sigma0 = 1000 1/m, sigma1 ~ 7 s/m: the
fastest rate ~ 7e4 1/s, a few hundred thousand RHS evaluations per 30 s of Fig. 8 (about a
second compiled).

Energy bookkeeping: the friction force F_i = T_i - T_{i-1} on the cable does the work
integral F_i v_i dt; that is exactly the mechanical energy the rig loses (the trajectory's
``power_friction``), and ``E(0) - E(t) + W_em = W_friction + W_damping`` holds for LuGre as for
the other laws. Of F_i v_i, part is stored in the bristles, E_b,i = 1/2 sigma0 N_i z_i^2
(N_i the normal force of pulley i), part dissipated; :func:`bristle_energy` gives E_b so the
dissipated work W_friction - (E_b(t) - E_b(0)) can be reported. E_b is tiny here (below
mu_s N z_ps / 2 ~ 2e-6 J) compared with the joules dissipated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from pendulab.models import parameters as P
from pendulab.models.generated.equations import pulley_tensions
from pendulab.models.rig_terms import cable_speeds, excitation

PRESLIDING_DISPLACEMENT = 1.0e-5
"""z_ps (m): the chosen presliding displacement of the cable over a pulley."""
DAMPING_RATIO = 0.3
"""zeta of the presliding (bristle) mode used to choose sigma1."""


def presliding_parameters(mu_static: float, normal_force: float, mass: float,
                          z_ps: float = PRESLIDING_DISPLACEMENT,
                          zeta: float = DAMPING_RATIO) -> tuple[float, float]:
    """(sigma0 in 1/m, sigma1 in s/m) from the presliding displacement z_ps (m), a typical
    normal force N (N) and the inertia m (kg) the bristle spring acts on."""
    sigma0 = mu_static / z_ps
    sigma1 = 2.0 * zeta * math.sqrt(sigma0 * mass / normal_force)
    return sigma0, sigma1


@njit(cache=True, error_model="numpy")
def lugre_g(v, mu, p):
    """Stribeck curve of the LuGre model (dimensionless friction coefficient)."""
    mus = mu * p[P.LUGRE_STATIC]
    vs = p[P.LUGRE_VS]
    return mu + (mus - mu) * math.exp(-(v / vs) ** 2)


@njit(cache=True, error_model="numpy")
def lugre_zdot(z, v, mu, p):
    """Bristle rate z' (m/s) at deflection z (m), sliding speed v (m/s), kinetic mu (-)."""
    g = lugre_g(v, mu, p)
    if g <= 0.0:
        return v
    return v - p[P.LUGRE_SIGMA0] * abs(v) * z / g


@njit(cache=True, error_model="numpy")
def lugre_sigma1(v, p):
    """Bristle damping (s/m), faded out above the Stribeck speed: sigma1 exp(-(v / v_s)^2).

    A constant sigma1 adds sigma1 z' ~ sigma1 v to f while the bristle loads after a start or
    a reversal at speed v: with sigma1 ~ 10 s/m and v ~ 1 m/s that is f ~ 10, kappa far beyond
    the pulley law's pole at 2 (Canudas de Wit et al. 1995 and Olsson propose this fading for
    the same reason: the damping belongs to the presliding regime only).
    """
    vs = p[P.LUGRE_VS]
    return p[P.LUGRE_SIGMA1] * math.exp(-(v / vs) ** 2)



@njit(cache=True, error_model="numpy")
def lugre_coefficients(y, v1, v2, p):
    """Signed friction coefficients f1, f2 (-) of both pulleys from the bristle states in y
    (at p[IDX_Z]) and the sliding speeds v1, v2 (m/s)."""
    iz = int(p[P.IDX_Z])
    z1, z2 = y[iz], y[iz + 1]
    s0 = p[P.LUGRE_SIGMA0]
    f1 = s0 * z1 + lugre_sigma1(v1, p) * lugre_zdot(z1, v1, p[P.MU1], p)
    f2 = s0 * z2 + lugre_sigma1(v2, p) * lugre_zdot(z2, v2, p[P.MU2], p)
    return f1, f2


@dataclass(frozen=True)
class LuGre:
    """The LuGre law of both pulleys (parameters as in the module docstring)."""

    mu: tuple[float, float]
    sigma0: float
    sigma1: float
    stribeck_speed: float
    static_ratio: float
    p: np.ndarray

    @classmethod
    def from_scenario(cls, sc) -> LuGre:
        f = sc.friction
        packed_sc = sc if f.model == "lugre" else sc.replace(**{"friction.model": "lugre"})
        return cls(tuple(float(m) for m in f.mu), float(f.sigma0), float(f.sigma1),
                   float(f.stribeck_speed), float(f.static_ratio), P.pack(packed_sc).p)

    @property
    def presliding_displacement(self) -> tuple[float, float]:
        """z_ps,i = mu_s,i / sigma0 (m)."""
        return tuple(self.static_ratio * m / self.sigma0 for m in self.mu)

    def stribeck(self, v: float, pulley: int = 2) -> float:
        """g(v) (-), the steady sliding coefficient at speed v (m/s)."""
        return float(lugre_g(float(v), self.mu[pulley - 1], self.p))

    def bristle_rate(self, z: float, v: float, pulley: int = 2) -> float:
        """z' (m/s) at deflection z (m) and sliding speed v (m/s)."""
        return float(lugre_zdot(float(z), float(v), self.mu[pulley - 1], self.p))

    def coefficient(self, z: float, v: float, pulley: int = 2) -> float:
        """Signed friction coefficient sigma0 z + sigma1 z' (-)."""
        return self.sigma0 * z + float(lugre_sigma1(float(v), self.p)) * self.bristle_rate(
            z, v, pulley)

    def steady_deflection(self, v: float, pulley: int = 2) -> float:
        """z (m) of steady sliding at speed v."""
        return float(np.sign(v)) * self.stribeck(v, pulley) / self.sigma0


def bristle_energy(scenario, ds, z: np.ndarray) -> np.ndarray:
    """E_b(t) = sum_i 1/2 sigma0 N_i z_i^2 (J) along a reference trajectory of a LuGre scenario.

    z (n, 2) are the bristle states (m) at the trajectory's samples (the Trajectory carries only
    the 8 coordinates: take them from the integrator's full state, columns p[IDX_Z] and the
    next). N_i = w_i (T_i + T_{i-1}) / 2 is the pulley's normal force
    (w_i = sqrt(2 (1 - cos alpha_i)), tensions in the law's normal-tension frame).
    """
    f = scenario.friction
    p = P.pack(scenario).p
    z = np.asarray(z, dtype=float)
    T0 = ds["tension"].values
    phi1, l1d = ds["phi1"].values, ds["l1_dot"].values
    E = np.zeros(T0.size)
    y = np.zeros(int(p[P.N_STATE]))
    iz = int(p[P.IDX_Z])
    for i in range(T0.size):
        t = float(ds["time"].values[i])
        X0d_i = excitation(t, p)[1]
        y[2], y[4] = phi1[i], l1d[i]
        y[iz], y[iz + 1] = z[i]
        v1, v2 = cable_speeds(y, X0d_i, p)
        f1, f2 = lugre_coefficients(y, v1, v2, p)
        T0n = T0[i] if f.normal_tension == "dynamic" else scenario.rig.M * scenario.rig.g - (
            ds["F_em"].values[i])
        P1, Q1, P2, Q2 = pulley_tensions(phi1[i], l1d[i], X0d_i, f1, f2, f.d[0], f.d[1],
                                         p[P.CS])
        T1 = P1 * T0n + Q1
        T2 = P2 * T0n + Q2
        w2 = math.sqrt(max(2.0 * (1.0 - math.sin(phi1[i])), 0.0))
        N1 = math.sqrt(2.0) * (T0n + T1) / 2.0
        N2 = w2 * (T1 + T2) / 2.0
        E[i] = 0.5 * f.sigma0 * (N1 * z[i, 0] ** 2 + N2 * z[i, 1] ** 2)
    return E
