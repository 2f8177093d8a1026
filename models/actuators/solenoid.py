"""The solenoid pair on the counterweight: charge-model force on the ring-magnet plunger M.

Physics (``docs/physics.md``, "Solenoid pair on the counterweight"; the paper's eqs. 16-21 are
garbled):
the axially magnetised ring magnet (remanence Br, diameters d1 < d2, length l) is replaced by
two magnetic surface charges +-Br/mu0 on its annular end faces; the force on a face is its
charge times the coil field averaged over the face. Three ways to take that average:

- ``"on_axis"``: the field on the axis, B0(z), as in the paper (closed form for a thick coil);
- ``"corrected"``: the second-order expansion of the off-axis field averaged over the annulus,
  B_avg = B0 - (r1^2 + r2^2)/8 * B0''  (B0'' in closed form);
- ``"exact"``: the exact average. The flux of the coil field through a disk of radius r is the
  mutual inductance of the disk's rim and each current loop (complete elliptic integrals), so
  the face integral is exact and only the coil's winding cross-section is integrated numerically
  (Gauss-Legendre, orders chosen from the geometry for ~1e-10 relative error).

Conventions: x is M's position relative to the pair's centre along M's line of motion (m, model
Y axis, pointing down), i.e. ``x = yM - coils.center``; forces are in N and POSITIVE UPWARD.
Coil B (the upper coil, at x = -d/2) and coil A (the lower one, at x = +d/2) carry opposite
currents; with a positive current and ``sign = +1`` the upper coil attracts M upward when M is
below it, so the force at the pair's centre is positive (upward, against gravity).

Switching: both coils are in series (same current), so the pair's time constant is that of one
coil, tau = L/R (the two coils' mutual inductance is neglected). A square-wave drive of period P
and duty D switches the supply on at t = 0 with zero current; while on the current rises as
1 - (1 - i0) exp(-t/tau), while off it decays as i0 exp(-t/tau) through the free-wheeling path.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.constants import mu_0
from scipy.special import ellipe, ellipk

from pendulab.scenario import Coil, Coils, Magnet, check_section

__all__ = [
    "MODELS",
    "CoilGeometry",
    "MagnetGeometry",
    "SWITCHING",
    "SingleCoil",
    "SolenoidPair",
    "axial_field",
    "axial_field_d2",
    "classify_force_shape",
    "current_fraction",
    "current_fraction_array",
    "face_field",
    "loop_field_z",
    "loop_mutual_inductance",
    "quadrature_orders",
    "single_coil_force",
    "solenoid_force_kernel",
    "validate_coils",
]

MODELS = ("on_axis", "corrected", "exact")
SWITCHING = ("none", "square")
FloatArray = NDArray[np.float64]


# ---------------------------------------------------------------------------------------------
# geometry records: anything with the attributes of pendulab.scenario.Coil and Magnet


# the scenario's own records (SI units): one coil, and the ring-magnet plunger
CoilGeometry = Coil
MagnetGeometry = Magnet


def _coil(c: Any) -> CoilGeometry:
    return c if isinstance(c, CoilGeometry) else CoilGeometry(
        float(c.length), float(c.inner_radius), float(c.outer_radius), float(c.turns),
        float(c.resistance), float(c.inductance))


def _magnet(m: Any) -> MagnetGeometry:
    return m if isinstance(m, MagnetGeometry) else MagnetGeometry(
        float(m.remanence), float(m.inner_diameter), float(m.outer_diameter), float(m.length))


# ---------------------------------------------------------------------------------------------
# fields of a thick coil


def axial_field(z: ArrayLike, coil: Any, current: float = 1.0) -> FloatArray:
    """On-axis field Bz (T) of a thick coil centred at z = 0, at axial positions z (m).

    Closed form of the field of a uniform winding (N turns over radii R1..R2, length Lc)."""
    c = _coil(coil)
    z = np.asarray(z, dtype=float)
    R1, R2, Lc = c.inner_radius, c.outer_radius, c.length

    def f(u: FloatArray) -> FloatArray:
        return u * np.log((R2 + np.hypot(R2, u)) / (R1 + np.hypot(R1, u)))

    pre = mu_0 * c.turns * current / (2.0 * Lc * (R2 - R1))
    return pre * (f(z + Lc / 2) - f(z - Lc / 2))


def axial_field_d2(z: ArrayLike, coil: Any, current: float = 1.0) -> FloatArray:
    """Second axial derivative d^2 Bz/dz^2 (T/m^2) of the thick coil's on-axis field.

    With f(u) = u ln[(R2 + s2)/(R1 + s1)], s = sqrt(R^2 + u^2): f' = ln(...) - R2/s2 + R1/s1 and
    f'' = g(R2) - g(R1), g(R) = u/(s (R + s)) + R u/s^3 (no cancellation at u = 0)."""
    c = _coil(coil)
    z = np.asarray(z, dtype=float)
    R1, R2, Lc = c.inner_radius, c.outer_radius, c.length

    def g(u: FloatArray, R: float) -> FloatArray:
        s = np.hypot(R, u)
        return u / (s * (R + s)) + R * u / s**3

    def f2(u: FloatArray) -> FloatArray:
        return g(u, R2) - g(u, R1)

    pre = mu_0 * c.turns * current / (2.0 * Lc * (R2 - R1))
    return pre * (f2(z + Lc / 2) - f2(z - Lc / 2))


def loop_mutual_inductance(r: ArrayLike, a: ArrayLike, dz: ArrayLike) -> FloatArray:
    """Mutual inductance (H) of two coaxial circles of radii r, a (m) at axial distance dz (m).

    Equals the flux (Wb per A) of a loop of radius a through a disk of radius r; 0 for r = 0."""
    r, a, dz = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (r, a, dz)))
    m = 4.0 * a * r / ((a + r) ** 2 + dz**2)
    k = np.sqrt(m)
    with np.errstate(divide="ignore", invalid="ignore"):
        # (2/k)[(1 - m/2) K - E] loses ~log10(8/m) digits to cancellation for small m; at the
        # rig's largest distances that is still ~1e-13 relative, so no series branch is needed
        val = mu_0 * np.sqrt(a * r) * (2.0 / k) * ((1.0 - m / 2.0) * ellipk(m) - ellipe(m))
    return np.where(m > 0.0, val, 0.0)


def loop_field_z(r: ArrayLike, z: ArrayLike, a: float, current: float = 1.0) -> FloatArray:
    """Axial field Bz (T) at radius r, height z (m) of a loop of radius a (m) in z = 0, current
    ``current`` (A); the classic complete-elliptic-integral form (finite for r != a or z != 0)."""
    r, z = np.broadcast_arrays(np.asarray(r, dtype=float), np.asarray(z, dtype=float))
    q = (a + r) ** 2 + z**2
    m = 4.0 * a * r / q
    return (mu_0 * current / (2.0 * np.pi * np.sqrt(q))
            * (ellipk(m) + (a**2 - r**2 - z**2) / ((a - r) ** 2 + z**2) * ellipe(m)))


@functools.lru_cache(maxsize=64)
def _gauss(n: int) -> tuple[FloatArray, FloatArray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def _order(gap: float, half_width: float, digits: float = 11.0, lo: int = 8, hi: int = 160) -> int:
    """Gauss-Legendre order for ~10^-digits error when the integrand's nearest singularity lies
    ``gap`` (m) beyond an interval of half-width ``half_width`` (m), purely imaginary-offset
    (worst case): the error falls like rho^(-2n), rho = g + sqrt(1 + g^2), g = gap/half_width."""
    g = max(gap, 1e-9) / half_width
    rho = g + math.sqrt(1.0 + g * g)
    return int(min(hi, max(lo, math.ceil(digits * math.log(10.0) / (2.0 * math.log(rho))))))


def quadrature_orders(coil: Any, magnet: Any) -> tuple[int, int]:
    """(n_R, n_z) Gauss-Legendre orders over the winding's radius and length for the exact model.

    The integrand (mutual inductance of a face rim and a winding loop) is singular where the two
    circles meet; the radial gap between the magnet and the winding sets the convergence rate."""
    c, mg = _coil(coil), _magnet(magnet)
    gap = c.inner_radius - mg.outer_diameter / 2.0
    n_r = _order(gap, (c.outer_radius - c.inner_radius) / 2.0)
    n_z = _order(gap, c.length / 2.0)
    return n_r, n_z


def face_field(z: ArrayLike, coil: Any, magnet: Any, model: str = "on_axis",
               current: float = 1.0, orders: tuple[int, int] | None = None,
               chunk: int = 256) -> FloatArray:
    """Coil field Bz (T) averaged over the magnet's annular face at axial offset z (m) from the
    coil centre, per the ``model`` ("on_axis", "corrected", "exact"); ``orders`` overrides the
    exact model's (n_R, n_z) quadrature orders."""
    c, mg = _coil(coil), _magnet(magnet)
    z = np.asarray(z, dtype=float)
    if model == "on_axis":
        return axial_field(z, c, current)
    r1, r2 = mg.inner_diameter / 2.0, mg.outer_diameter / 2.0
    if model == "corrected":
        return axial_field(z, c, current) - (r1**2 + r2**2) / 8.0 * axial_field_d2(z, c, current)
    if model != "exact":
        raise ValueError(f"unknown solenoid model {model!r}; expected one of {MODELS}")
    n_r, n_z = orders if orders is not None else quadrature_orders(c, mg)
    xr, wr = _gauss(n_r)
    xz, wz = _gauss(n_z)
    R1, R2, Lc = c.inner_radius, c.outer_radius, c.length
    R = 0.5 * (R1 + R2) + 0.5 * (R2 - R1) * xr
    zc = 0.5 * Lc * xz
    # winding density (turns per m^2) times the two Gauss-Legendre Jacobians
    w2d = np.outer(wr, wz) * (c.turns / (Lc * (R2 - R1))) * (0.5 * (R2 - R1)) * (0.5 * Lc)
    # the flux is even in z: evaluate each distinct |z| once (a symmetric grid halves the work)
    za = np.round(np.abs(z.ravel()), 12)
    uniq, inv = np.unique(za, return_inverse=True)
    flux = np.empty(uniq.size)
    Rg = R[None, :, None]
    for s in range(0, uniq.size, chunk):
        dz = uniq[s:s + chunk, None, None] - zc[None, None, :]
        phi = loop_mutual_inductance(r2, Rg, dz)
        if r1 > 0.0:
            phi = phi - loop_mutual_inductance(r1, Rg, dz)
        flux[s:s + chunk] = np.einsum("kij,ij->k", phi, w2d)
    area = np.pi * (r2**2 - r1**2)
    return (current * flux[inv] / area).reshape(z.shape)


def single_coil_force(x: ArrayLike, coil: Any, magnet: Any, model: str = "on_axis",
                      current: float = 1.0) -> FloatArray:
    """Charge-model force F_x(x) (N; docs/physics.md) of one coil centred at 0 on the magnet
    centred at x (m): Br pi (d2^2 - d1^2)/(4 mu0) [B(x - l/2) - B(x + l/2)], B the face-averaged
    field.

    Positive means toward -x (upward, for a coil above M): the coil attracts the magnet."""
    mg = _magnet(magnet)
    x = np.asarray(x, dtype=float)
    q = mg.remanence * np.pi * (mg.outer_diameter**2 - mg.inner_diameter**2) / (4.0 * mu_0)
    h = mg.length / 2.0
    both = face_field(np.stack([x - h, x + h]), coil, mg, model, current)
    return q * (both[0] - both[1])


# ---------------------------------------------------------------------------------------------
# switching


@numba.njit(cache=True, error_model="numpy")
def current_fraction(t: float, period: float, duty: float, tau: float) -> float:
    """i(t)/I (-) of the square-wave drive (compiled scalar; see :func:`current_fraction_array`).

    t in s, period in s, duty in (0, 1), tau = L/R in s."""
    if t <= 0.0:
        return 0.0
    t_on = duty * period
    a = math.exp(-t_on / tau)
    b = math.exp(-(period - t_on) / tau)
    n = math.floor(t / period)
    s = t - n * period
    # the current at the start of period n follows c_{n+1} = b (1 - a) + a b c_n from c_0 = 0
    c_inf = b * (1.0 - a) / (1.0 - a * b)
    c_n = c_inf * (1.0 - (a * b) ** n)
    if s < t_on:
        return 1.0 - (1.0 - c_n) * math.exp(-s / tau)
    e_n = 1.0 - (1.0 - c_n) * a
    return e_n * math.exp(-(s - t_on) / tau)


def current_fraction_array(t: ArrayLike, period: float, duty: float, tau: float) -> FloatArray:
    """i(t)/I (-) of the square-wave drive, vectorised over t (s): on for duty*period from each
    period's start, first-order rise/decay with tau = L/R (s), zero current before t = 0.

    Exact per half-period: the current carried into period n is c_inf (1 - (ab)^n) with
    a = exp(-D P/tau), b = exp(-(1 - D) P/tau), c_inf = b (1 - a)/(1 - ab)."""
    t = np.asarray(t, dtype=float)
    t_on = duty * period
    a = math.exp(-t_on / tau)
    b = math.exp(-(period - t_on) / tau)
    tp = np.maximum(t, 0.0)
    n = np.floor(tp / period)
    s = tp - n * period
    c_inf = b * (1.0 - a) / (1.0 - a * b)
    c_n = c_inf * (1.0 - (a * b) ** n)
    on = 1.0 - (1.0 - c_n) * np.exp(-s / tau)
    off = (1.0 - (1.0 - c_n) * a) * np.exp(-np.maximum(s - t_on, 0.0) / tau)
    return np.where(t <= 0.0, 0.0, np.where(s < t_on, on, off))


# ---------------------------------------------------------------------------------------------
# compiled force for the reference integrator (closed-form models only)

# layout of the float64 parameter vector of :func:`solenoid_force_kernel` (see kernel_params)
K_MODEL, K_AMP, K_DIST, K_LC, K_R1, K_R2, K_TURNS, K_Q, K_LM, K_RR = range(10)
K_SWITCH, K_PERIOD, K_DUTY, K_TAU, K_SINGLE = range(10, 15)
K_SIZE = 15


@numba.njit(cache=True, error_model="numpy")
def _face_field_scalar(z: float, p: NDArray[np.float64]) -> float:
    Lc, R1, R2 = p[K_LC], p[K_R1], p[K_R2]
    pre = mu_0 * p[K_TURNS] / (2.0 * Lc * (R2 - R1))
    b = 0.0
    b2 = 0.0
    for u, sgn in ((z + 0.5 * Lc, 1.0), (z - 0.5 * Lc, -1.0)):
        s1 = math.sqrt(R1 * R1 + u * u)
        s2 = math.sqrt(R2 * R2 + u * u)
        b += sgn * u * math.log((R2 + s2) / (R1 + s1))
        b2 += sgn * (u / (s2 * (R2 + s2)) + R2 * u / s2**3 - u / (s1 * (R1 + s1))
                     - R1 * u / s1**3)
    if p[K_MODEL] == 1.0:
        return pre * (b - p[K_RR] * b2)
    return pre * b


@numba.njit(cache=True, error_model="numpy")
def _single_scalar(x: float, p: NDArray[np.float64]) -> float:
    h = 0.5 * p[K_LM]
    return p[K_Q] * (_face_field_scalar(x - h, p) - _face_field_scalar(x + h, p))


@numba.njit(cache=True, error_model="numpy")
def solenoid_force_kernel(x: float, t: float, p: NDArray[np.float64]) -> float:
    """Force (N, positive upward) at x (m) and t (s) for the parameter vector p of
    ``kernel_params()``: the compiled twin of ``force(x, t)`` for "on_axis"/"corrected"."""
    if p[K_SINGLE] == 1.0:
        f = _single_scalar(x, p)
    else:
        h = 0.5 * p[K_DIST]
        f = _single_scalar(x + h, p) - _single_scalar(x - h, p)
    if p[K_SWITCH] == 1.0:
        f *= current_fraction(t, p[K_PERIOD], p[K_DUTY], p[K_TAU])
    return p[K_AMP] * f


# ---------------------------------------------------------------------------------------------
# the actuators


class _Driven:
    """Shared drive logic: full current (A), switching wave, polarity."""

    coil: Any
    magnet: Any
    current_amplitude: float
    switching: str
    period: float
    duty: float
    model: str
    sign: float

    @property
    def tau(self) -> float:
        """Electrical time constant L/R (s) of the (series) coil circuit."""
        c = _coil(self.coil)
        return c.inductance / c.resistance

    def current(self, t: ArrayLike) -> FloatArray:
        """Coil current i(t) (A) at times t (s)."""
        t = np.asarray(t, dtype=float)
        if self.switching == "none":
            return np.full(t.shape, float(self.current_amplitude))
        if self.switching == "square":
            return self.current_amplitude * current_fraction_array(
                t, self.period, self.duty, self.tau)
        raise ValueError(f"unknown switching {self.switching!r}; expected one of {SWITCHING}")

    def _shape(self, x: FloatArray) -> FloatArray:
        raise NotImplementedError

    def kernel_params(self) -> NDArray[np.float64]:
        """The parameter vector of :func:`solenoid_force_kernel` (compiled integrators).

        The exact model has no closed form to compile: it raises ValueError."""
        if self.model == "exact":
            raise ValueError("the exact solenoid model has no compiled kernel; use "
                             "coils.model = 'corrected' (within 1 % of it) in compiled runs")
        c, m = _coil(self.coil), _magnet(self.magnet)
        p = np.zeros(K_SIZE)
        p[K_MODEL] = 0.0 if self.model == "on_axis" else 1.0
        p[K_AMP] = self.sign * self.current_amplitude
        p[K_DIST] = getattr(self, "distance", 0.0)
        p[K_LC], p[K_R1], p[K_R2], p[K_TURNS] = (c.length, c.inner_radius, c.outer_radius,
                                                 c.turns)
        p[K_Q] = m.remanence * np.pi * (m.outer_diameter**2 - m.inner_diameter**2) / (4 * mu_0)
        p[K_LM] = m.length
        p[K_RR] = ((m.inner_diameter / 2) ** 2 + (m.outer_diameter / 2) ** 2) / 8.0
        p[K_SWITCH] = 1.0 if self.switching == "square" else 0.0
        p[K_PERIOD], p[K_DUTY], p[K_TAU] = self.period, self.duty, self.tau
        p[K_SINGLE] = 1.0 if isinstance(self, SingleCoil) else 0.0
        return p

    def static_force(self, x: ArrayLike) -> FloatArray:
        """Force (N, positive upward) at full current, at positions x (m, Y down)."""
        x = np.asarray(x, dtype=float)
        return self.sign * self.current_amplitude * self._shape(x)

    def force(self, x: ArrayLike, t: ArrayLike | None = None) -> FloatArray:
        """Force (N, positive upward) at positions x (m) and times t (s; None: full current).

        The coil field is linear in the current and the magnet is rigid, so
        F(x, t) = i(t)/I * F_I(x); x and t broadcast."""
        x = np.asarray(x, dtype=float)
        if t is None or self.switching == "none":
            return self.static_force(x)
        return self.sign * self.current(t) * self._shape(x)


@dataclass(frozen=True)
class SolenoidPair(_Driven):
    """Two identical coaxial coils at centre distance ``distance`` (m), counter-wound in series.

    ``force(x, t)`` (N, positive upward) at x = yM - center (m): pair F(x) = F_x(x + d/2) -
    F_x(x - d/2) with :func:`single_coil_force` F_x, i.e. docs/physics.md's F_x(x - d/2) -
    F_x(x + d/2)
    with the overall sign that makes the centre force positive for I > 0 and sign = +1."""

    coil: Any = CoilGeometry()
    magnet: Any = MagnetGeometry()
    distance: float = 0.083
    current_amplitude: float = 3.0
    switching: str = "none"
    period: float = 1.0
    duty: float = 0.5
    model: str = "on_axis"
    sign: float = 1.0
    center: float = 0.0

    def __init__(self, coil: Any = None, magnet: Any = None, distance: float = 0.083,
                 current: float = 3.0, switching: str = "none", period: float = 1.0,
                 duty: float = 0.5, model: str = "on_axis", sign: float = 1.0,
                 center: float = 0.0, current_amplitude: float | None = None) -> None:
        # current_amplitude: the field's own name, so that dataclasses.replace works
        current = current if current_amplitude is None else current_amplitude
        if model not in MODELS:
            raise ValueError(f"unknown solenoid model {model!r}; expected one of {MODELS}")
        if switching not in SWITCHING:
            raise ValueError(f"unknown switching {switching!r}; expected one of {SWITCHING}")
        values = dict(coil=_coil(coil or CoilGeometry()),
                      magnet=_magnet(magnet or MagnetGeometry()), distance=float(distance),
                      current_amplitude=float(current), switching=switching,
                      period=float(period), duty=float(duty), model=model, sign=float(sign),
                      center=float(center))
        for k, v in values.items():
            object.__setattr__(self, k, v)

    def _shape(self, x: FloatArray) -> FloatArray:
        h = self.distance / 2.0
        f = single_coil_force(np.stack([x + h, x - h]), self.coil, self.magnet, self.model)
        return f[0] - f[1]

    def force_on_M(self, yM: ArrayLike, t: ArrayLike | None = None) -> FloatArray:
        """Force (N, positive upward) with M at model coordinate yM (m, Y down)."""
        return self.force(np.asarray(yM, dtype=float) - self.center, t)

    def with_model(self, model: str) -> SolenoidPair:
        """The same pair with another field-average model."""
        return SolenoidPair(self.coil, self.magnet, self.distance, self.current_amplitude,
                            self.switching, self.period, self.duty, model, self.sign,
                            self.center)

    @classmethod
    def from_scenario(cls, scenario: Any) -> SolenoidPair:
        """The pair of a scenario's ``[coils]`` table (``enabled`` is the caller's business)."""
        c = scenario.coils
        return cls(c.coil, c.magnet, c.distance, c.current, c.switching, c.period, c.duty,
                   c.model, c.sign, c.center)

    @staticmethod
    def single(coil: Any = None, magnet: Any = None, current: float = 3.0,
               switching: str = "none", period: float = 1.0, duty: float = 0.5,
               model: str = "on_axis", sign: float = 1.0) -> SingleCoil:
        """One coil alone (the pair's upper coil), for the OLF/SPF shapes of Fig. 6."""
        return SingleCoil(coil, magnet, current, switching, period, duty, model, sign)


@dataclass(frozen=True)
class SingleCoil(_Driven):
    """One coil centred at x = 0, with the polarity of the pair's upper coil: it attracts M
    upward when M is below it (x > 0). ``force(x, t)`` in N, positive upward; x in m (Y down)."""

    coil: Any = CoilGeometry()
    magnet: Any = MagnetGeometry()
    current_amplitude: float = 3.0
    switching: str = "none"
    period: float = 1.0
    duty: float = 0.5
    model: str = "on_axis"
    sign: float = 1.0

    def __init__(self, coil: Any = None, magnet: Any = None, current: float = 3.0,
                 switching: str = "none", period: float = 1.0, duty: float = 0.5,
                 model: str = "on_axis", sign: float = 1.0,
                 current_amplitude: float | None = None) -> None:
        current = current if current_amplitude is None else current_amplitude
        if model not in MODELS:
            raise ValueError(f"unknown solenoid model {model!r}; expected one of {MODELS}")
        if switching not in SWITCHING:
            raise ValueError(f"unknown switching {switching!r}; expected one of {SWITCHING}")
        values = dict(coil=_coil(coil or CoilGeometry()),
                      magnet=_magnet(magnet or MagnetGeometry()),
                      current_amplitude=float(current), switching=switching,
                      period=float(period), duty=float(duty), model=model, sign=float(sign))
        for k, v in values.items():
            object.__setattr__(self, k, v)

    def _shape(self, x: FloatArray) -> FloatArray:
        return single_coil_force(x, self.coil, self.magnet, self.model)


# ---------------------------------------------------------------------------------------------
# force-shape classification (the paper's QCF / OLF / SPF / DPF)


def _lobes(F: FloatArray, floor: float) -> list[tuple[int, int]]:
    """Maximal index ranges [i, j) of constant sign; |F| below ``floor`` joins the run before."""
    s = np.sign(np.where(np.abs(F) < floor, 0.0, F))
    for n in range(1, s.size):  # carry the sign through (near-)zeros
        if s[n] == 0:
            s[n] = s[n - 1]
    out, i = [], 0
    for n in range(1, s.size + 1):
        if n == s.size or s[n] != s[i]:
            if s[i] != 0:
                out.append((i, n))
            i = n
    return out


def classify_force_shape(x: ArrayLike, F: ArrayLike, flat_tol: float = 0.02,
                         plateau_ratio: float = 0.35, lobe_floor: float = 0.2) -> str:
    """The shape of a force curve F(x) (N) over the window x (m, increasing): one of

    - ``"OLF"`` oblique linear force: no interior extremum (a monotonic flank), or exactly two
      significant lobes of opposite sign (a single coil: linear through 0 between them);
    - ``"DPF"`` double peak: the main lobe has two maxima with a dip deeper than ``flat_tol``;
    - ``"QCF"`` quasi-constant: one maximum and a top flat within ``flat_tol`` over at least
      ``plateau_ratio`` of the lobe's full width at half maximum;
    - ``"SPF"`` single peak: otherwise.

    Lobes whose peak is below ``lobe_floor`` times max |F| are ignored (tails, noise)."""
    x = np.asarray(x, dtype=float)
    F = np.asarray(F, dtype=float)
    if x.shape != F.shape or x.ndim != 1 or x.size < 5:
        raise ValueError("x and F must be 1-D arrays of the same length (>= 5 points)")
    fmax = float(np.max(np.abs(F)))
    if fmax == 0.0:
        return "OLF"
    lobes = [(i, j) for i, j in _lobes(F, 1e-9 * fmax)
             if np.max(np.abs(F[i:j])) >= lobe_floor * fmax]
    k = int(np.argmax(np.abs(F)))
    if k in (0, F.size - 1):
        return "OLF"
    if len(lobes) == 2 and np.sign(F[lobes[0][0]]) != np.sign(F[lobes[1][0]]):
        return "OLF"
    i, j = next((i, j) for i, j in lobes if i <= k < j)
    g = np.sign(F[k]) * F[i:j]  # the main lobe, made positive
    peak = float(np.max(g))
    # local maxima within the lobe; a dip between two of them deeper than flat_tol -> DPF
    interior = np.flatnonzero((g[1:-1] >= g[:-2]) & (g[1:-1] > g[2:])) + 1
    maxima = [m for m in interior if g[m] >= (1.0 - 0.5) * peak]
    if len(maxima) >= 2:
        dip = float(np.min(g[maxima[0]:maxima[-1] + 1]))
        if dip < (1.0 - flat_tol) * min(g[maxima[0]], g[maxima[-1]]):
            return "DPF"
    xs = x[i:j]
    top = xs[g >= (1.0 - flat_tol) * peak]
    half = xs[g >= 0.5 * peak]
    plateau = float(top[-1] - top[0])
    fwhm = float(half[-1] - half[0])
    return "QCF" if fwhm > 0 and plateau >= plateau_ratio * fwhm else "SPF"


# ---------------------------------------------------------------------------------------------
# scenario validation


def validate_coils(coils: Coils) -> None:
    """Check a scenario's ``[coils]`` table for geometry that the model cannot represent.

    The rules live beside the fields of :class:`pendulab.scenario.Coils` (a scenario checks
    them once, on load); this applies them to a table built in code. Raises
    :class:`pendulab.scenario.ScenarioError` naming the key and the value."""
    check_section(coils, "coils")
