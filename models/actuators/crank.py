"""Crank-slider drive of the moving pulley O2 (paper sec. 3.5, eqs. 22-23, Fig. 7).

Geometry of the stand (model frame, m): the servo axis is at (x0, y0); the crank of length a
turns with the servo angle alpha, so its pin sits at

    x1 = x0 - a sin(alpha),   y1 = y0 + a cos(alpha);

the rod of length b joins the pin to the slider, which runs on the line y = y2 at x = x2
(the slider carries O2, and x2 is the excitation X0 in the crank frame). Closing the rod gives

    (x0 - x2 - a sin alpha)^2 + (y0 - y2 + a cos alpha)^2 = b^2,

i.e. P sin(alpha) + Q cos(alpha) = R with P = 2 a (x2 - x0), Q = 2 a (y0 - y2) and
R = b^2 - a^2 - (x2 - x0)^2 - (y2 - y0)^2. The paper's eq. (23) drops the y0^2 term of R, which
is harmless only for its own Fig. 7 case (y0 = 0); see docs/physics.md "Crank drive".

Conventions
-----------
* alpha (rad) is measured from the +y direction of the model frame towards -x: alpha = 0 puts
  the pin at (x0, y0 + a); a positive alpha moves the pin towards -x while cos(alpha) > 0.
* ``branch`` (+1 / -1) picks one of the two inverse-kinematics solutions: it is the sign of the
  z-component of (pin - axis) x (slider - axis). Along a slider motion it can change only at a
  dead centre (crank and rod in line), which is the edge of the reachable set, so a fixed branch
  gives an alpha(t) that is continuous in time by construction (no unwrapping is needed).
* ``rod_side`` (+1 / -1) is sign(x2 - x1), the side of the pin on which the slider lies; the
  forward map x2(alpha) needs it. Along a servo motion it can change only where the rod stands
  perpendicular to the rail, where x2 is not a function of alpha, so it too stays fixed.
* The rod angle beta = atan2(y1 - y2, x1 - x2) (rad) is the paper's: sin(beta) = (y1 - y2)/b,
  cos(beta) = (x1 - x2)/b (eq. 22).

Modes
-----
``"slider_sine"`` (Fig. 7): the slider follows X0 = x2 = f0 sin(omega t + theta) exactly and the
servo angle alpha(t) comes from the closed-form inverse kinematics. ``"servo_sine"``: the servo
follows alpha(t) = alpha_mid + alpha_amp sin(omega t + theta) and the slider does what the
linkage makes; X0 is then measured from the slider's position at the mean angle,
X0 = x2(alpha(t)) - x2(alpha_mid), so X0 = 0 at alpha = alpha_mid (the mean of X0 over a period
is not zero in general: the linkage is nonlinear).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pendulab.errors import ScenarioError
from pendulab.models.actuators.excitation_kinds import KIND_CRANK_SERVO_SINE, KIND_SINE

if TYPE_CHECKING:
    from pendulab.scenario import Scenario

__all__ = ["CrankDrive", "servo_sine_slider", "sine_deviation"]

FloatArray = NDArray[np.float64]


def _scenario_error(key: str, value: Any, why: str) -> Exception:
    return ScenarioError(f"scenario key '{key}' = {value!r}: {why}")


def _sign(v: float) -> int:
    return 1 if v >= 0.0 else -1


@dataclass(frozen=True)
class CrankDrive:
    """Crank-slider excitation: crank a and rod b (m), servo axis (x0, y0) (m), rail y = y2 (m).

    ``f0`` (m), ``omega`` (rad/s), ``theta`` (rad) describe the sine of the driven member: the
    slider in ``mode="slider_sine"``, the servo angle in ``mode="servo_sine"`` (then with
    ``alpha_mid``, ``alpha_amp`` in rad). ``branch`` / ``rod_side`` (see the module docstring)
    are chosen automatically when None:

    * ``branch``: in slider_sine, the solution at the mid stroke x2 = 0 whose rod lies closer to
      parallel with the rail (smaller |y1 - y2|), because that rod pushes the slider along its
      rail instead of into it; in servo_sine, the one of the configuration at alpha_mid.
    * ``rod_side``: in slider_sine, the one of the chosen branch at x2 = 0; in servo_sine, the
      slider position at alpha_mid nearer the frame origin x = 0 (the pulley's nominal place).

    The whole motion is checked on construction: a stroke that leaves the reachable set (or
    touches a dead centre, where alpha' is infinite) raises :class:`pendulab.scenario.ScenarioError`
    naming the geometry.
    """

    crank: float
    rod: float
    x0: float
    y0: float
    y2: float
    mode: str = "slider_sine"
    f0: float = 0.0
    omega: float = 0.0
    theta: float = 0.0
    alpha_mid: float = 0.0
    alpha_amp: float = 0.0
    branch: int | None = None
    rod_side: int | None = None
    # derived on construction: 2 pi k that puts alpha at the reference point into (-pi, pi]
    alpha_offset: float = field(init=False, default=0.0)
    # servo_sine: x2 at alpha_mid (m), the origin of X0
    x_mid: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        if self.mode not in ("slider_sine", "servo_sine"):
            raise _scenario_error("excitation.crank.mode", self.mode,
                                  "must be one of slider_sine, servo_sine")
        for key, v in (("crank", self.crank), ("rod", self.rod)):
            if not v > 0:
                raise _scenario_error(f"excitation.crank.{key}", v, "must be > 0")
        for key in ("branch", "rod_side"):
            v = getattr(self, key)
            if v is not None and v not in (1, -1):
                raise _scenario_error(f"excitation.crank.{key}", v, "must be +1 or -1")
        if self.mode == "slider_sine":
            self._setup_slider_sine()
        else:
            self._setup_servo_sine()

    # -- construction helpers ------------------------------------------------------------------
    def _set(self, **kw: Any) -> None:
        for k, v in kw.items():
            object.__setattr__(self, k, v)

    def _geometry_text(self) -> str:
        return (f"crank {self.crank:g} m, rod {self.rod:g} m, servo axis ({self.x0:g}, "
                f"{self.y0:g}) m, slider line y2 = {self.y2:g} m")

    def _setup_slider_sine(self) -> None:
        f0 = abs(self.f0)
        ivals = self.reachable_intervals()
        # a sine reaches both ends of [-f0, f0] whatever theta is; interiors are open because
        # the dead centres at the ends of a reachable interval have alpha' = infinity
        if not any(lo < -f0 and f0 < hi for lo, hi in ivals):
            bad = self._first_unreachable(-f0, f0, ivals)
            reach = ", ".join(f"({lo:.6g}, {hi:.6g})" for lo, hi in ivals) or "none"
            raise _scenario_error(
                "excitation.crank.rod", self.rod,
                f"slider position x2 = {bad:.6g} m is unreachable with {self._geometry_text()}"
                f" (reachable x2, m: {reach}; the stroke excitation.f0 = {self.f0:g} m spans "
                f"+-{f0:g} m)")
        if self.branch is None:
            h = [self._pin(self._raw_angle(0.0, s))[1] - self.y2 for s in (1, -1)]
            self._set(branch=1 if abs(h[0]) <= abs(h[1]) else -1)
        a_ref = self._raw_angle(0.0, self.branch)
        self._set(alpha_offset=-2.0 * math.pi * math.floor((a_ref + math.pi) / (2 * math.pi)))
        if self.rod_side is None:
            self._set(rod_side=_sign(0.0 - self._pin(a_ref)[0]))

    def _setup_servo_sine(self) -> None:
        lo = self.alpha_mid - abs(self.alpha_amp)
        hi = self.alpha_mid + abs(self.alpha_amp)
        # largest |y1 - y2| over the swept angles: cos is extremal at the ends or at k pi
        cand = [lo, hi] + [k * math.pi for k in range(math.ceil(lo / math.pi),
                                                     math.floor(hi / math.pi) + 1)]
        worst = max(cand, key=lambda al: abs(self.y0 + self.crank * math.cos(al) - self.y2))
        hgt = self.y0 + self.crank * math.cos(worst) - self.y2
        if not abs(hgt) < self.rod:
            raise _scenario_error(
                "excitation.crank.alpha_amp", self.alpha_amp,
                f"servo angle alpha = {worst:.6g} rad puts the crank pin {abs(hgt):.6g} m from "
                f"the slider line, out of reach of the rod, with {self._geometry_text()} "
                f"(alpha_mid = {self.alpha_mid:g} rad)")
        x1, y1 = self._pin(self.alpha_mid)
        if self.rod_side is None:
            self._set(rod_side=_sign(0.0 - x1))
        x_mid = float(self.slider_position(self.alpha_mid))
        self._set(x_mid=x_mid)
        if self.branch is None:
            cross = (x1 - self.x0) * (self.y2 - self.y0) - (y1 - self.y0) * (x_mid - self.x0)
            self._set(branch=_sign(cross))
        a_raw = self._raw_angle(x_mid, self.branch)
        self._set(alpha_offset=2.0 * math.pi * round((self.alpha_mid - a_raw) / (2 * math.pi)))

    def _first_unreachable(self, lo: float, hi: float,
                           ivals: list[tuple[float, float]]) -> float:
        # the stroke end (or the hole's centre x0) that lies outside the reachable set
        for x in (hi, lo, min(max(self.x0, lo), hi)):
            if not any(a < x < b for a, b in ivals):
                return x
        # both ends reachable but in different intervals: the hole lies in between
        return min(max(self.x0, lo), hi)

    def _pin(self, alpha: ArrayLike) -> tuple[Any, Any]:
        al = np.asarray(alpha, dtype=float)
        return self.x0 - self.crank * np.sin(al), self.y0 + self.crank * np.cos(al)

    def _pqr(self, x2: ArrayLike) -> tuple[FloatArray, float, FloatArray]:
        x2 = np.asarray(x2, dtype=float)
        a, b = self.crank, self.rod
        P = 2.0 * a * (x2 - self.x0)
        Q = 2.0 * a * (self.y0 - self.y2)
        R = b * b - a * a - (x2 - self.x0) ** 2 - (self.y2 - self.y0) ** 2
        return P, Q, R

    def _raw_angle(self, x2: ArrayLike, branch: int) -> FloatArray:
        P, Q, R = self._pqr(x2)
        rho2 = P * P + Q * Q
        disc = rho2 - R * R
        if np.any(disc < 0.0):
            bad = np.atleast_1d(np.asarray(x2, dtype=float))[np.atleast_1d(disc < 0.0)][0]
            raise _scenario_error(
                "excitation.crank.rod", self.rod,
                f"slider position x2 = {bad:.6g} m is unreachable with {self._geometry_text()}")
        # P sin + Q cos = rho cos(alpha - phi) with phi = atan2(P, Q); Q is fixed by the geometry,
        # so taking phi on the side of Q's sign keeps phi(x2) continuous (no jump at P = 0)
        phi = np.arctan2(P, Q) if Q >= 0.0 else np.arctan2(-P, -Q) + math.pi
        # gamma = acos(R / rho), written with atan2 to stay accurate near the dead centres
        gamma = np.arctan2(np.sqrt(disc), R)
        return phi + branch * gamma

    # -- kinematics ------------------------------------------------------------------------------
    def reachable_intervals(self) -> list[tuple[float, float]]:
        """Open intervals of slider positions x2 (m) the linkage reaches, in increasing order."""
        a, b, dy = self.crank, self.rod, self.y2 - self.y0
        outer2 = (a + b) ** 2 - dy * dy
        if outer2 <= 0.0:
            return []
        outer = math.sqrt(outer2)
        inner = math.sqrt(max((b - a) ** 2 - dy * dy, 0.0))
        if inner == 0.0:
            return [(self.x0 - outer, self.x0 + outer)]
        return [(self.x0 - outer, self.x0 - inner), (self.x0 + inner, self.x0 + outer)]

    def servo_angle(self, x2: ArrayLike) -> FloatArray:
        """Servo angle alpha (rad) that puts the slider at x2 (m): closed form, vectorised.

        Raises :class:`pendulab.scenario.ScenarioError` for an unreachable x2
        (|R| > sqrt(P^2 + Q^2)).
        """
        return self._raw_angle(x2, self.branch) + self.alpha_offset

    def servo_angle_derivatives(self, x2: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(alpha, d alpha/d x2, d^2 alpha/d x2^2) in rad, rad/m, rad/m^2 (implicit function)."""
        x2 = np.asarray(x2, dtype=float)
        al = self.servo_angle(x2)
        P, Q, R = self._pqr(x2)
        s, c = np.sin(al), np.cos(al)
        x1 = self.x0 - self.crank * s
        # G(alpha, x2) = P sin + Q cos - R = 0; G_alpha = 0 only at the (excluded) dead centres
        G_a = P * c - Q * s
        G_x = 2.0 * (x2 - x1)
        G_aa = -(P * s + Q * c)
        G_ax = 2.0 * self.crank * c
        G_xx = 2.0
        d1 = -G_x / G_a
        d2 = -(G_xx + 2.0 * G_ax * d1 + G_aa * d1 * d1) / G_a
        return al, d1, d2

    def slider_position(self, alpha: ArrayLike, rod_side: ArrayLike | None = None) -> FloatArray:
        """Forward kinematics: slider x2 (m) for the servo angle alpha (rad), vectorised.

        ``rod_side`` (+1 / -1, default the drive's) is sign(x2 - x1); pass the one of each point
        to invert :meth:`servo_angle` across a place where the rod stands perpendicular to the
        rail.
        """
        return self.slider_derivatives(alpha, rod_side)[0]

    def slider_derivatives(self, alpha: ArrayLike, rod_side: ArrayLike | None = None
                           ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(x2, d x2/d alpha, d^2 x2/d alpha^2) in m, m/rad, m/rad^2."""
        al = np.asarray(alpha, dtype=float)
        sd = self.rod_side if rod_side is None else np.asarray(rod_side, dtype=float)
        a, b = self.crank, self.rod
        s, c = np.sin(al), np.cos(al)
        h = self.y0 + a * c - self.y2
        # (b - h)(b + h) rather than b^2 - h^2: fewer digits lost near a rod standing upright
        w2 = (b - h) * (b + h)
        if np.any(w2 <= 0.0):
            bad = np.atleast_1d(al)[np.atleast_1d(w2 <= 0.0)][0]
            raise _scenario_error(
                "excitation.crank.rod", b,
                f"servo angle alpha = {bad:.6g} rad puts the crank pin out of reach of the "
                f"slider line with {self._geometry_text()}")
        w = np.sqrt(w2)
        h1, h2 = -a * s, -a * c
        w1 = -h * h1 / w
        wpp = -(h1 * h1 + h * h2 + w1 * w1) / w
        x2 = self.x0 - a * s + sd * w
        return x2, -a * c + sd * w1, a * s + sd * wpp

    def rod_angle(self, alpha: ArrayLike, x2: ArrayLike) -> FloatArray:
        """Rod angle beta = atan2(y1 - y2, x1 - x2) (rad), the paper's eq. (22)."""
        x1, y1 = self._pin(alpha)
        return np.arctan2(y1 - self.y2, x1 - np.asarray(x2, dtype=float))

    # -- time histories --------------------------------------------------------------------------
    def servo_state(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(alpha, alpha', alpha'') at time t (s): rad, rad/s, rad/s^2, vectorised."""
        ph = self.omega * np.asarray(t, dtype=float) + self.theta
        if self.mode == "servo_sine":
            A, w = self.alpha_amp, self.omega
            return self.alpha_mid + A * np.sin(ph), A * w * np.cos(ph), -A * w * w * np.sin(ph)
        x, xd, xdd = self._sine(ph)
        al, d1, d2 = self.servo_angle_derivatives(x)
        return al, d1 * xd, d2 * xd * xd + d1 * xdd

    def servo_angle_rate(self, t: ArrayLike) -> FloatArray:
        """alpha'(t) (rad/s)."""
        return self.servo_state(t)[1]

    def servo_angle_acceleration(self, t: ArrayLike) -> FloatArray:
        """alpha''(t) (rad/s^2)."""
        return self.servo_state(t)[2]

    def _sine(self, ph: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        f, w = self.f0, self.omega
        return f * np.sin(ph), f * w * np.cos(ph), -f * w * w * np.sin(ph)

    def state(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(X0, X0', X0'') at time t (s): m, m/s, m/s^2, vectorised."""
        ph = self.omega * np.asarray(t, dtype=float) + self.theta
        if self.mode == "slider_sine":
            return self._sine(ph)
        al, ald, aldd = self.servo_state(t)
        x2, d1, d2 = self.slider_derivatives(al)
        return x2 - self.x_mid, d1 * ald, d2 * ald * ald + d1 * aldd

    def position(self, t: ArrayLike) -> FloatArray:
        """X0(t) (m)."""
        return self.state(t)[0]

    def velocity(self, t: ArrayLike) -> FloatArray:
        """X0'(t) (m/s)."""
        return self.state(t)[1]

    def acceleration(self, t: ArrayLike) -> FloatArray:
        """X0''(t) (m/s^2)."""
        return self.state(t)[2]

    def kernel_params(self) -> tuple[int, tuple[float, ...]]:
        """Kind code and numbers for the compiled reference kernel.

        slider_sine: ``(KIND_SINE, (f0, omega, theta))``, since X0 is then exactly a sine.
        servo_sine: ``(KIND_CRANK_SERVO_SINE, (a, b, x0, y0, y2, alpha_mid, alpha_amp, omega,
        theta, branch, x_mid))`` for :func:`servo_sine_slider`, where ``branch`` is the rod side
        (the branch the forward map needs).
        """
        if self.mode == "slider_sine":
            return KIND_SINE, (float(self.f0), float(self.omega), float(self.theta))
        return KIND_CRANK_SERVO_SINE, tuple(float(v) for v in (
            self.crank, self.rod, self.x0, self.y0, self.y2, self.alpha_mid, self.alpha_amp,
            self.omega, self.theta, self.rod_side, self.x_mid))

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> CrankDrive:
        """The drive of ``scenario.excitation`` (kind "crank"); branches chosen automatically."""
        e, k = scenario.excitation, scenario.excitation.crank
        return cls(crank=k.crank, rod=k.rod, x0=k.x0, y0=k.y0, y2=k.y2, mode=k.mode, f0=e.f0,
                   omega=e.omega, theta=e.theta, alpha_mid=k.alpha_mid, alpha_amp=k.alpha_amp)


@numba.njit(cache=True, error_model="numpy")
def servo_sine_slider(t: float, prm: np.ndarray) -> tuple[float, float, float]:
    """(X0, X0', X0'') in m, m/s, m/s^2 of the servo_sine crank drive at time t (s).

    ``prm`` is the float64 array of :meth:`CrankDrive.kernel_params` (servo_sine).
    """
    a, b, x0, y0, y2 = prm[0], prm[1], prm[2], prm[3], prm[4]
    amid, aamp, w, th, side, xmid = prm[5], prm[6], prm[7], prm[8], prm[9], prm[10]
    ph = w * t + th
    al = amid + aamp * math.sin(ph)
    ald = aamp * w * math.cos(ph)
    aldd = -aamp * w * w * math.sin(ph)
    s, c = math.sin(al), math.cos(al)
    h = y0 + a * c - y2
    wr = math.sqrt((b - h) * (b + h))
    h1, h2 = -a * s, -a * c
    w1 = -h * h1 / wr
    wpp = -(h1 * h1 + h * h2 + w1 * w1) / wr
    x2 = x0 - a * s + side * wr
    d1 = -a * c + side * w1
    d2 = a * s + side * wpp
    return x2 - xmid, d1 * ald, d2 * ald * ald + d1 * aldd


def sine_deviation(t: ArrayLike, y: ArrayLike, omega: float) -> tuple[float, FloatArray]:
    """How far y(t) is from a pure sine of angular frequency omega (rad/s).

    Least-squares fit y ~ c0 + c1 sin(omega t) + c2 cos(omega t); returns the relative RMS
    RMS(y - fit) / RMS(fit - c0) (dimensionless) and the coefficients (c0, c1, c2). Use whole
    periods of t so the fit is not biased by a partial one.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    A = np.column_stack([np.ones_like(t), np.sin(omega * t), np.cos(omega * t)])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    fit = A @ coef
    dev = float(np.sqrt(np.mean((y - fit) ** 2)) / np.sqrt(np.mean((fit - coef[0]) ** 2)))
    return dev, coef
