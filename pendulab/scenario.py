"""Scenario files: TOML -> frozen, validated dataclasses (SI units throughout).

A scenario names the rig, its actuators, the initial state, the simulation settings and the
engine options. Every key has a default (the paper's Fig. 9 set; the file format is in
``docs/scenarios.md``), unknown keys are errors, and every user error is a
:class:`ScenarioError` whose message names the key and the offending value.

A scenario file may say ``base = "other.toml"`` (resolved next to it) or ``base =
"fig09_bifurcation"`` (a bundled name) to start from another file, and may hold
``[variants.<name>]`` tables of dotted overrides (and an optional ``description`` of the
variant); ``name:variant`` selects one (``conservative:quick``), which also adds the tag
``<name>`` to the scenario's tags.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import tomllib
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pendulab.errors import ScenarioError, did_you_mean

__all__ = [
    "Scenario",
    "ScenarioError",
    "check_section",
    "did_you_mean",
    "field_choices",
    "field_unit",
    "quantity",
    "fraction",
    "within",
    "load_scenario",
    "list_scenarios",
    "scenario_dir",
    "parse_overrides",
    "variant_description",
]


# ---------------------------------------------------------------------------------------------
# rules: each field states its rule beside its default; a section's rules that tie two of its
# fields together are its ``_check`` method. Both run once, in one walk (:func:`check_section`).


@dataclass(frozen=True)
class _Rule:
    """A condition on one value (each element of a tuple) and what the message says if not."""

    holds: Callable[[Any], bool]
    why: str
    choices: tuple[str, ...] = ()


_RULE = "rule"
#: the metadata key of a field's SI unit (none for a count or a ratio); the docs' scenario
#: reference and ``pendulab new`` print it
UNIT = "unit"


def _ruled(default: Any, rule: _Rule | None, unit: str = "") -> Any:
    metadata: dict[str, Any] = {_RULE: rule} if rule is not None else {}
    if unit:
        metadata[UNIT] = unit
    return field(default=default, metadata=metadata)


def quantity(default: Any, unit: str) -> Any:
    """A field without a rule of its own, in ``unit``."""
    return _ruled(default, None, unit)


def positive(default: Any, unit: str = "") -> Any:
    """A field that must be > 0."""
    return _ruled(default, _Rule(lambda v: v > 0, "must be > 0"), unit)


def non_negative(default: Any, why: str = "must be >= 0", unit: str = "") -> Any:
    """A field that must be >= 0."""
    return _ruled(default, _Rule(lambda v: v >= 0, why), unit)


def within(default: Any, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False,
           unit: str = "") -> Any:
    """A field that must lie in [lo, hi] (an end ``*_open`` excluded)."""
    def holds(v: Any) -> bool:
        return (lo < v if lo_open else lo <= v) and (v < hi if hi_open else v <= hi)
    text = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    return _ruled(default, _Rule(holds, f"must lie in {text}{' ' + unit if unit else ''}"), unit)


def tolerance(default: float) -> Any:
    """An integrator tolerance: in [1e-15, 1) (below, round-off alone exceeds it)."""
    return within(default, 1e-15, 1.0, hi_open=True)


def fraction(default: float) -> Any:
    """A field that must lie in (0, 1): a relative or absolute tolerance, a duty cycle."""
    return within(default, 0.0, 1.0, lo_open=True, hi_open=True)


def field_unit(section: type, name: str) -> str:
    """The SI unit of a field, e.g. ``field_unit(Rig, "k") == "N/m"`` ("" for none)."""
    f = next(f for f in dataclasses.fields(section) if f.name == name)
    return f.metadata.get(UNIT, "")


def text(default: str, max_length: int = 200) -> Any:
    """A printable one-line text (it becomes a file attribute and a plot title)."""
    return _ruled(default, _Rule(lambda v: v.isprintable() and len(v) <= max_length,
                                 f"must be printable text of at most {max_length} characters"))


def one_of(default: str, choices: tuple[str, ...]) -> Any:
    """A field that must be one of ``choices``."""
    return _ruled(default, _Rule(lambda v: v in choices, "must be one of " + ", ".join(choices),
                                 choices))


def field_choices(section: type, name: str) -> tuple[str, ...]:
    """The allowed values of a ``one_of`` field, e.g. ``field_choices(Friction, "model")``."""
    rule = next(f for f in dataclasses.fields(section) if f.name == name).metadata.get(_RULE)
    return rule.choices if rule is not None else ()


def _quote(key: str) -> str:
    # a key that is not printable (a control character from a --set) is shown escaped, so
    # that the message stays one line
    return f"'{key}'" if key.isprintable() else repr(key)


def _err(key: str, value: Any, why: str) -> ScenarioError:
    if isinstance(value, tuple):
        value = list(value)
    return ScenarioError(f"scenario key {_quote(key)} = {value!r}: {why}")


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def check_section(section: Any, prefix: str = "") -> None:
    """Check a section (any scenario dataclass) and everything in it against its rules.

    ``prefix`` is the section's dotted key (``"coils"``), used in the messages. Field rules
    come first, then the section's own cross-field rules, inner sections before outer ones,
    so that a cross-field rule may rely on its fields being valid. Raises
    :class:`ScenarioError` naming the key and the value.
    """
    for f in dataclasses.fields(section):
        key = _join(prefix, f.name)
        value = getattr(section, f.name)
        if dataclasses.is_dataclass(value):
            check_section(value, key)
            continue
        rule = f.metadata.get(_RULE)
        values = value if isinstance(value, tuple) else (value,)
        if rule is not None and not all(rule.holds(v) for v in values):
            raise _err(key, value, rule.why)
    own = getattr(section, "_check", None)
    if own is not None:
        own(prefix)


# ---------------------------------------------------------------------------------------------
# the data model


class _PicklesAsContent:
    """Pickles a frozen section as its plain content (:func:`to_dict`) and rebuilds it with the
    builder that made it, so a worker process or a dask worker gets an equal object without
    the scenario file. The default pickle fails on the read-only mappings
    (:class:`types.MappingProxyType`) that the section holds."""

    def __reduce__(self) -> tuple[Any, tuple[type, dict[str, Any]]]:
        return (_from_content, (type(self), to_dict(self)))


def _from_content(cls: type, content: dict[str, Any]) -> Any:
    # The content was validated when the object was first built; rebuilding only restores the
    # frozen types (tuples, read-only mappings, nested sections).
    return _build_dc(cls, content, "")


#: bounds of the rig and its initial state: a mass (kg), a length (m), an angle (rad) and a
#: rate (m/s, rad/s); far beyond a bench rig, small enough that plots and grids stay finite
MAX_MASS, MAX_LENGTH, MAX_ANGLE, MAX_RATE = 1.0e6, 1.0e3, 1.0e3, 1.0e4


@dataclass(frozen=True)
class Rig:
    """Masses (kg), geometry (m), link stiffness (N/m) and damping (N s/m), gravity (m/s^2)."""

    M: float = within(1.135, 0.0, MAX_MASS, lo_open=True, unit="kg")
    m1: float = within(0.6, 0.0, MAX_MASS, lo_open=True, unit="kg")
    m2: float = within(0.52, 0.0, MAX_MASS, lo_open=True, unit="kg")
    s: float = within(1.0, 0.0, MAX_LENGTH, lo_open=True, unit="m")
    Ln: float = within(12.0, 0.0, MAX_LENGTH, lo_open=True, unit="m")
    l20: float = within(0.5, 0.0, MAX_LENGTH, unit="m")
    k: float = non_negative(80.0, unit="N/m")
    c: float = non_negative(1.0, unit="N s/m")
    g: float = within(9.81, 0.0, 1.0e3, lo_open=True, unit="m/s^2")
    connection: str = one_of("spring", ("spring", "cable", "none"))
    cable: str = one_of("bilateral", ("bilateral", "unilateral"))
    # stiffness (N/m) of the tension-only m1-m2 rope used when connection = "cable"
    link_cable_stiffness: float = positive(1.0e5, unit="N/m")
    # the m1-m2 link of connection = "cable": a rope that goes slack ("unilateral", m2 free
    # while the link is shorter than l20) or a rigid rod of length l20 that may push
    # ("bilateral", the reference only); docs/physics.md, "The m1-m2 cable link"
    link: str = one_of("unilateral", ("unilateral", "bilateral"))
    # m1 hangs below the moving pulley and stops against it at l1 = pulley_radius + m1_radius
    # (m). The paper neglects the pulley's diameter and gives neither size; 15 mm (a 30 mm
    # pulley) and 20 mm (m1 as a 40 mm body) are this project's stated choice (docs/physics.md)
    pulley_radius: float = non_negative(0.015, unit="m")
    m1_radius: float = non_negative(0.020, unit="m")

    @property
    def l1_min(self) -> float:
        """l1's lower bound (m): m1's centre one pulley radius plus one m1 radius below O2."""
        return self.pulley_radius + self.m1_radius

    def _check(self, prefix: str) -> None:
        if self.connection == "spring" and self.k <= 0:
            raise _err(_join(prefix, "k"), self.k, "must be > 0 for connection = 'spring'")


@dataclass(frozen=True)
class Crank:
    """Crank-slider geometry (m): crank a, rod b, servo axis (x0, y0), slider line y = y2.

    Whether the stroke is reachable is the crank model's rule
    (:class:`pendulab.models.actuators.crank.CrankDrive`), checked with the whole scenario.
    """

    crank: float = positive(0.16, unit="m")
    rod: float = positive(0.18, unit="m")
    x0: float = quantity(-0.1, "m")
    y0: float = quantity(0.08, "m")
    # 0.0903 m puts the crank at alpha = 0 with the slider at x2 = 0 (the stand's alpha(0) = 0)
    y2: float = quantity(0.090334, "m")
    mode: str = one_of("slider_sine", ("slider_sine", "servo_sine"))
    # servo_sine: alpha(t) = alpha_mid + alpha_amp sin(omega t + theta) (rad)
    alpha_mid: float = quantity(0.0, "rad")
    alpha_amp: float = quantity(0.5, "rad")


@dataclass(frozen=True)
class Excitation:
    """Slider motion X0(t) = f0 sin(omega t + theta): f0 in m, omega in rad/s, theta in rad."""

    kind: str = one_of("sine", ("sine", "crank", "none"))
    f0: float = non_negative(0.046, unit="m")
    omega: float = non_negative(8.168, unit="rad/s")
    theta: float = quantity(0.0873, "rad")
    crank: Crank = field(default_factory=Crank)


@dataclass(frozen=True)
class Coil:
    """One of the two identical coils: length, radii (m), turns, resistance (ohm), inductance
    (H)."""

    length: float = positive(0.040, unit="m")
    inner_radius: float = positive(0.015, unit="m")
    outer_radius: float = positive(0.030, unit="m")
    turns: float = positive(700.0)
    resistance: float = positive(3.4, unit="ohm")
    inductance: float = positive(0.0121, unit="H")

    def _check(self, prefix: str) -> None:
        if self.inner_radius >= self.outer_radius:
            raise _err(_join(prefix, "inner_radius"), self.inner_radius,
                       f"must be < {_join(prefix, 'outer_radius')} = {self.outer_radius}")


@dataclass(frozen=True)
class Magnet:
    """The ring-magnet plunger: remanence (T), diameters and length (m)."""

    remanence: float = positive(1.2, unit="T")
    inner_diameter: float = non_negative(0.008, unit="m")
    outer_diameter: float = positive(0.022, unit="m")
    length: float = positive(0.040, unit="m")

    def _check(self, prefix: str) -> None:
        if self.inner_diameter >= self.outer_diameter:
            raise _err(_join(prefix, "inner_diameter"), self.inner_diameter,
                       f"must be < {_join(prefix, 'outer_diameter')} = {self.outer_diameter}")


@dataclass(frozen=True)
class Coils:
    """The solenoid pair acting on M. ``center`` is the pair's centre as a yM value (m)."""

    enabled: bool = False
    current: float = non_negative(3.0, "must be >= 0 (use coils.sign for the polarity)", "A")
    distance: float = positive(0.083, unit="m")
    center: float = quantity(0.0, "m")
    model: str = one_of("on_axis", ("on_axis", "corrected", "exact"))
    switching: str = one_of("none", ("none", "square"))
    period: float = positive(1.0, unit="s")
    duty: float = fraction(0.5)
    sign: float = 1.0
    coil: Coil = field(default_factory=Coil)
    magnet: Magnet = field(default_factory=Magnet)

    def _check(self, prefix: str) -> None:
        coil, magnet = self.coil, self.magnet
        if magnet.outer_diameter >= 2.0 * coil.inner_radius:
            raise _err(_join(prefix, "magnet.outer_diameter"), magnet.outer_diameter,
                       f"must be < the coil bore 2 * {_join(prefix, 'coil.inner_radius')} = "
                       f"{2.0 * coil.inner_radius:.6g} m (the plunger must fit inside the coils)")
        if self.distance < coil.length:
            raise _err(_join(prefix, "distance"), self.distance,
                       f"must be >= {_join(prefix, 'coil.length')} = {coil.length} (the coils "
                       "would overlap)")


@dataclass(frozen=True)
class Friction:
    """Pulley-bearing friction: mu (-), d (N s/m) per pulley [O1, O2], eps (m/s) tanh width."""

    model: str = one_of("none", ("none", "coulomb_viscous", "stick_slip", "lugre"))
    mu: tuple[float, float] = non_negative((0.0, 0.0))
    d: tuple[float, float] = non_negative((0.0, 0.0), unit="N s/m")
    eps: float = positive(1.0e-4, unit="m/s")
    normal_tension: str = one_of("dynamic", ("dynamic", "quasi_static"))
    cable_speed: str = one_of("per_pulley", ("per_pulley", "paper"))
    # LuGre bristles: stiffness sigma0 (1/m), damping sigma1 (s/m), Stribeck speed (m/s); the
    # defaults give a 10 um presliding displacement at mu = 0.01 (models/friction/lugre.py)
    sigma0: float = positive(1.0e3, unit="1/m")
    sigma1: float = non_negative(7.0, unit="s/m")
    stribeck_speed: float = positive(1.0e-3, unit="m/s")
    static_ratio: float = non_negative(1.0)

    def _check(self, prefix: str) -> None:
        if self.model == "none" and any(d > 0 for d in self.d):
            # one meaning on every backend: "none" is no bearing friction at all
            raise _err(_join(prefix, "d"), list(self.d),
                       "must be [0, 0] with friction.model = 'none' (for a purely viscous "
                       "bearing use friction.model = 'coulomb_viscous' with friction.mu = [0, 0])")


@dataclass(frozen=True)
class Initial:
    """Initial state: lengths in m, angles in rad, rates in m/s and rad/s.

    Its bounds depend on the rig and the excitation: :meth:`Scenario._check` holds them.
    """

    l1: float = quantity(0.49, "m")
    l2: float = within(0.1, -MAX_LENGTH, MAX_LENGTH, unit="m")
    # angles of a few hundred turns at most, rates far beyond what the rig can reach
    phi1: float = within(0.5236, -MAX_ANGLE, MAX_ANGLE, unit="rad")
    phi2: float = within(-0.5236, -MAX_ANGLE, MAX_ANGLE, unit="rad")
    l1_dot: float = within(0.0, -MAX_RATE, MAX_RATE, unit="m/s")
    l2_dot: float = within(0.0, -MAX_RATE, MAX_RATE, unit="m/s")
    phi1_dot: float = within(0.0, -MAX_RATE, MAX_RATE, unit="rad/s")
    phi2_dot: float = within(0.0, -MAX_RATE, MAX_RATE, unit="rad/s")


#: the longest time a scenario may name (s) and the most steps and output samples of a run: a
#: run is at most ~1e9 steps (hours of compiled work) and its samples fit in memory (~2 GB)
MAX_TIME = 1.0e9
MAX_STEPS = 1_000_000_000
MAX_OUTPUT_SAMPLES = 10_000_000


@dataclass(frozen=True)
class Simulation:
    """Time span (s), output step (s), integrator tolerances and method of the reference."""

    t_start: float = within(0.0, -MAX_TIME, MAX_TIME, unit="s")
    t_end: float = within(60.0, -MAX_TIME, MAX_TIME, unit="s")
    dt_output: float = positive(0.01, unit="s")
    rtol: float = tolerance(1.5e-6)
    atol: float = tolerance(1.5e-6)
    integrator: str = one_of("dopri5", ("dopri5", "dop853", "scipy", "scipy_dop853",
                                        "scipy_lsoda"))
    # accepted integrator steps (engines: fixed steps) a run may take
    max_steps: int = within(50_000_000, 1, MAX_STEPS)
    # comparison horizon for validation (s); 0: the whole run
    horizon: float = non_negative(0.0, unit="s")
    # wall-clock budget of one run (s): a run still going then stops with "budget_exceeded"
    max_wall_time: float = within(600.0, 0.0, 86_400.0, lo_open=True, unit="s")

    def _check(self, prefix: str) -> None:
        if self.t_end <= self.t_start:
            raise _err(_join(prefix, "t_end"), self.t_end,
                       f"must be > {_join(prefix, 't_start')} = {self.t_start}")
        span = self.t_end - self.t_start
        limit = min(self.max_steps, MAX_OUTPUT_SAMPLES)
        if span / self.dt_output > limit:
            raise _err(_join(prefix, "dt_output"), self.dt_output,
                       f"must be >= (t_end - t_start) / {limit} = {span / limit:.6g} s (at most "
                       f"min({_join(prefix, 'max_steps')}, {MAX_OUTPUT_SAMPLES}) output samples)")

    def span(self) -> float:
        """The run length t_end - t_start (s)."""
        return self.t_end - self.t_start


@dataclass(frozen=True)
class SweepValues:
    """``num`` values from ``start`` to ``stop`` (the swept key's unit)."""

    start: float = 7.9
    stop: float = 8.996
    num: int = within(250, 0, 100_000)


@dataclass(frozen=True)
class Sweep:
    """An orbit-diagram sweep: one scenario key over values, stroboscopic samples per period."""

    parameter: str = "excitation.omega"
    values: SweepValues = field(default_factory=SweepValues)
    periods: int = within(8000, 1, 10_000_000)
    record_from: int = non_negative(6000)
    continuation: bool = True
    parameter2: str = ""
    values2: SweepValues = field(default_factory=lambda: SweepValues(0.0, 0.0, 0))

    def _check(self, prefix: str) -> None:
        if self.record_from >= self.periods:
            raise _err(_join(prefix, "record_from"), self.record_from,
                       f"must be < {_join(prefix, 'periods')} = {self.periods}")


@dataclass(frozen=True)
class Lyapunov:
    """QR Lyapunov spectrum settings: re-orthonormalisation step and transient (s)."""

    dt: float = positive(0.1, unit="s")
    transient: float = within(500.0, 0.0, MAX_TIME, unit="s")
    n_exponents: int = _ruled(8, _Rule(lambda v: 1 <= v <= 8,
                                       "must be in 1..8 (the rig's state has 8 components)"))
    rtol: float = tolerance(1.0e-9)
    atol: float = tolerance(1.0e-9)


@dataclass(frozen=True)
class Study(_PicklesAsContent):
    """What ``pendulab run`` produces: a time history (default), or a figure study.

    ``kind``: "time_history" | "family" (one run per value of ``options.key``, overlaid) |
    "solenoid_force" | "crank_kinematics"; ``options`` is the study's own raw table.
    """

    kind: str = one_of("time_history", ("time_history", "family", "solenoid_force",
                                         "crank_kinematics"))
    options: Mapping[str, Any] = field(default_factory=lambda: types.MappingProxyType({}))


@dataclass(frozen=True)
class Scenario(_PicklesAsContent):
    """One validated scenario. ``backends`` maps an engine name to its (raw) option table."""

    name: str = text("unnamed")
    description: str = _ruled("", _Rule(lambda v: "\x00" not in v and len(v) <= 10_000,
                                        "must be text without NUL of at most 10000 characters"))
    tags: tuple[str, ...] = text(())
    rig: Rig = field(default_factory=Rig)
    excitation: Excitation = field(default_factory=Excitation)
    coils: Coils = field(default_factory=Coils)
    friction: Friction = field(default_factory=Friction)
    initial: Initial = field(default_factory=Initial)
    simulation: Simulation = field(default_factory=Simulation)
    sweep: Sweep = field(default_factory=Sweep)
    lyapunov: Lyapunov = field(default_factory=Lyapunov)
    study: Study = field(default_factory=Study)
    backends: Mapping[str, Mapping[str, Any]] = field(
        default_factory=lambda: types.MappingProxyType({})
    )
    source: str = ""  # the file it came from ("" when built in code)
    variant: str = ""

    def _check(self, prefix: str) -> None:
        """Rules across sections: the initial state must fit the rig at the excitation's start."""
        # the crank model checks its own stroke (unreachable or dead-centre geometry)
        from pendulab.models.actuators.excitation import excitation_from_scenario

        rig, initial = self.rig, self.initial
        x0 = float(excitation_from_scenario(self).position(self.simulation.t_start))
        upper = rig.Ln - rig.s - x0
        if not (rig.l1_min < initial.l1 < upper):
            raise _err("initial.l1", initial.l1,
                       "must lie in (rig.pulley_radius + rig.m1_radius, rig.Ln - rig.s - X0(0))"
                       f" = ({rig.l1_min:.6g}, {upper:.6g}) m (rig.Ln = {rig.Ln:g}, rig.s = "
                       f"{rig.s:g}, X0(0) = {x0:.6g} m from excitation.kind = "
                       f"{self.excitation.kind!r})")
        if rig.connection == "spring" and rig.l20 + initial.l2 <= 0:
            raise _err("initial.l2", initial.l2,
                       f"rig.l20 + initial.l2 must be > 0 (rig.l20 = {rig.l20})")
        self._check_backend_names()
        self._check_time_scales()
        from pendulab.study_options import check_study_options

        check_study_options(self)

    def _check_backend_names(self) -> None:
        if not self.backends:
            return
        from pendulab.registry import backend_names

        known = backend_names()
        for name, table in self.backends.items():
            if name not in known:
                raise _err(f"backends.{name}", dict(table),
                           f"unknown engine (registered: {', '.join(known)})")

    def _rates(self) -> list[tuple[str, float, float]]:
        """The fast rates (1/s) of the rig's dynamics: (key, its value, rate)."""
        r, f, e = self.rig, self.friction, self.excitation
        with np.errstate(all="ignore"):
            m1, m2 = np.float64(r.m1), np.float64(r.m2)
            m_link = m1 * m2 / (m1 + m2)  # the m1-m2 link's reduced mass (kg)
            m_all = r.M + m1 + m2
            out = [("excitation.omega", e.omega, e.omega if e.kind != "none" else 0.0)]
            m_default = Rig.m1 * Rig.m2 / (Rig.m1 + Rig.m2)
            link = []  # (key, value, rate, the rate with the default masses)
            if r.connection == "spring":
                link = [("rig.k", r.k, np.sqrt(r.k / m_link), np.sqrt(r.k / m_default)),
                        ("rig.c", r.c, r.c / m_link, r.c / m_default)]
            elif r.connection == "cable":
                kc = r.link_cable_stiffness
                link = [("rig.link_cable_stiffness", kc, np.sqrt(kc / m_link),
                         np.sqrt(kc / m_default))]
            # a link that the default masses would resolve: the light mass is to blame
            lighter = ("rig.m1", r.m1) if r.m1 <= r.m2 else ("rig.m2", r.m2)
            for key, value, rate, as_default in link:
                out.append((*lighter, rate) if self._feasible(as_default)
                           else (key, value, rate))
            mu = max(*f.mu, f.static_ratio * max(f.mu))
            # friction forces scale with the cable tension, about the rig's weight per pulley;
            # the tanh width eps is no such scale: it is stiff only while a bearing's sliding
            # speed is within eps of 0, which the step control resolves locally (a plain sgn,
            # eps = 1e-13, runs the 30 s unforced case in 898k evaluations)
            if f.model == "lugre" and mu > 0:
                # bristle relaxation sigma0 |v| / g(v) at ~1 m/s, presliding sqrt(sigma0 N / m)
                out.append(("friction.sigma0", f.sigma0,
                            max(f.sigma0 * _TYPICAL_SPEED / mu, math.sqrt(f.sigma0 * r.g))))
                out.append(("friction.sigma1", f.sigma1, f.sigma1 * r.g))
            if f.model != "none":
                out.append(("friction.d", list(f.d), max(f.d) / m_all))
        return out

    def _feasible(self, rate: float) -> bool:
        """Whether explicit steps resolve ``rate`` (1/s) within the step limit."""
        return bool(self.simulation.span() * rate / _STABLE_RATE_STEP
                    <= self.simulation.max_steps)

    def _check_time_scales(self) -> None:
        """Refuse a rig whose fastest time scale needs more integrator steps than
        ``simulation.max_steps`` over the run: explicit steps must resolve it."""
        sim = self.simulation
        rates = [(k, v, float(rate)) for k, v, rate in self._rates()]
        key, value, rate = max(rates, key=lambda kv: kv[2] if math.isfinite(kv[2]) else math.inf)
        steps = sim.span() * rate / _STABLE_RATE_STEP
        if not self._feasible(rate):
            scale = 1.0 / rate if rate > 0 else math.inf
            raise _err(key, value,
                       f"makes the run infeasible: its time scale {scale:.3g} s needs about "
                       f"{steps:.3g} integrator steps over t_end - t_start = {sim.span():g} s, "
                       f"more than simulation.max_steps = {sim.max_steps}")

    # -- conveniences ----------------------------------------------------------------------
    def replace(self, **overrides: Any) -> Scenario:
        """A copy with dotted-key overrides applied and validated (``{"rig.M": 1.2}``)."""
        data = to_dict(self)
        for key, value in overrides.items():
            _set_dotted(data, key, value)
        return _build(data, self.source, self.variant)

    def to_dict(self) -> dict[str, Any]:
        return to_dict(self)

    @property
    def hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the resolved parameters, for provenance."""
        d = to_dict(self)
        for k in ("source", "description"):
            d.pop(k, None)
        blob = json.dumps(d, sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    @property
    def full_name(self) -> str:
        return f"{self.name}:{self.variant}" if self.variant else self.name

    def backend_options(self, backend: str) -> Mapping[str, Any]:
        return self.backends.get(backend, types.MappingProxyType({}))

    def initial_state(self) -> list[float]:
        i = self.initial
        return [i.l1, i.l2, i.phi1, i.phi2, i.l1_dot, i.l2_dot, i.phi1_dot, i.phi2_dot]


# ---------------------------------------------------------------------------------------------
# building and validating


#: the largest integer a scenario may hold (the compiled code's int64, with room to spare)
_INT_LIMIT = 2**53


def _coerce(key: str, value: Any, tp: Any) -> Any:
    origin = typing.get_origin(tp)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _err(key, value, "expected a number")
        v = float(value)
        if not math.isfinite(v):
            raise _err(key, value, "expected a finite number")
        return v
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _err(key, value, "expected an integer")
        if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
            raise _err(key, value, "expected an integer")
        if abs(value) > _INT_LIMIT:
            raise _err(key, value, f"must lie in [-{_INT_LIMIT}, {_INT_LIMIT}]")
        return int(value)
    if tp is bool:
        if not isinstance(value, bool):
            raise _err(key, value, "expected true or false")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise _err(key, value, "expected a string")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise _err(key, value, "expected an array")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(f"{key}[{i}]", v, args[0]) for i, v in enumerate(value))
        if len(value) != len(args):
            raise _err(key, value, f"expected an array of {len(args)} values")
        return tuple(_coerce(f"{key}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args)))
    raise TypeError(f"unsupported field type {tp!r} for {key}")  # a bug, not a user error


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    # resolving the string annotations was half of a Scenario.replace (one per sweep point)
    return typing.get_type_hints(cls)


def _build_dc(cls: type, data: Any, prefix: str) -> Any:
    if not isinstance(data, Mapping):
        raise _err(prefix, data, "expected a table")
    hints = _type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            raise _err(f"{prefix}.{key}" if prefix else key, data[key],
                       "unknown key" + did_you_mean(str(key), names))
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        key = f"{prefix}.{f.name}" if prefix else f.name
        tp = hints[f.name]
        value = data[f.name]
        if dataclasses.is_dataclass(tp):
            if isinstance(value, Mapping) and f.default_factory is not dataclasses.MISSING:
                # a partial table completes the field's own default (sweep.values2 is 0:0:0),
                # not the section class's
                value = _deep_merge(to_dict(f.default_factory()), value)
            kwargs[f.name] = _build_dc(tp, value, key)
        elif f.name == "options":
            if not isinstance(value, Mapping):
                raise _err(key, value, "expected a table")
            kwargs[f.name] = types.MappingProxyType(dict(value))
        elif f.name == "backends":
            if not isinstance(value, Mapping):
                raise _err(key, value, "expected a table of engine option tables")
            tables = {}
            for eng, opts in value.items():
                if not isinstance(opts, Mapping):
                    raise _err(f"backends.{eng}", opts, "expected a table of options")
                tables[eng] = types.MappingProxyType(dict(opts))
            kwargs[f.name] = types.MappingProxyType(tables)
        else:
            kwargs[f.name] = _coerce(key, value, tp)
    return cls(**kwargs)


def _build(data: Mapping[str, Any], source: str = "", variant: str = "") -> Scenario:
    data = dict(data)
    data.pop("base", None)
    data.pop("variants", None)
    data["source"] = source
    data["variant"] = variant
    sc = _build_dc(Scenario, data, "")
    check_section(sc)
    return sc


def to_dict(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {k: to_dict(v) for k, v in obj.items()}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


#: the rate x step an explicit Runge-Kutta step stays stable and accurate at (about 3 for
#: Dormand-Prince on a real or an imaginary eigenvalue)
_STABLE_RATE_STEP = 3.0
#: the cable speed (m/s) at which a friction law's fastest rate is estimated
_TYPICAL_SPEED = 1.0

#: keys the loader sets itself: an override of them would be silently replaced or dropped
_LOADER_KEYS = ("source", "variant")
#: fields whose tables are free-form (engine options, a study's options)
_FREE_TABLES = ("backends", "options")


def _check_key(key: str, value: Any) -> None:
    """Reject a dotted override key that names no scenario field, naming the whole key."""
    parts = key.split(".")
    if not all(parts):
        raise _err(key, value, "malformed key")
    if parts[0] in _LOADER_KEYS:
        raise _err(key, value, "set by the loader, not by a scenario")
    cls: Any = Scenario
    for depth, part in enumerate(parts):
        fields = {f.name for f in dataclasses.fields(cls)}
        if part not in fields:
            where = _quote(".".join(parts[:depth])) if depth else "a scenario"
            raise _err(key, value, f"unknown key (no {_quote(part)} in {where})"
                       + did_you_mean(part, fields))
        if part in _FREE_TABLES:
            if part == "backends" and depth + 1 < len(parts):
                from pendulab.registry import backend_names

                if parts[depth + 1] not in backend_names():
                    raise _err(key, value, f"unknown engine {_quote(parts[depth + 1])} "
                                           f"(registered: {', '.join(backend_names())})")
            return
        tp = _type_hints(cls)[part]
        if depth < len(parts) - 1 and not dataclasses.is_dataclass(tp):
            raise _err(key, value, f"'{'.'.join(parts[:depth + 1])}' is not a table")
        cls = tp


def _set_dotted(data: dict, key: str, value: Any) -> None:
    _check_key(key, value)
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        nxt = node.get(p)
        if nxt is None:
            nxt = node[p] = {}
        elif not isinstance(nxt, dict):
            if isinstance(nxt, Mapping):
                nxt = node[p] = dict(nxt)
            else:
                raise _err(key, value, f"'{p}' is not a table")
        node = nxt
    node[parts[-1]] = value


def _deep_merge(base: dict, top: Mapping) -> dict:
    out = dict(base)
    for k, v in top.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(dict(out[k]), v)
        else:
            out[k] = v
    return out


# ---------------------------------------------------------------------------------------------
# files


def scenario_dir() -> Path:
    """The folder of the bundled scenario files."""
    import pendulab.scenarios as pkg

    return Path(pkg.__file__).parent


def _read_toml(path: Path, seen: tuple[Path, ...] = ()) -> dict:
    if path in seen:
        raise _err("base", str(path), "circular base reference")
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"scenario file '{path}': not found") from None
    except (IsADirectoryError, PermissionError, OSError) as exc:
        raise ScenarioError(f"scenario file '{path}': cannot be read ({exc.strerror})") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ScenarioError(f"scenario file '{path}': not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario file '{path}': invalid TOML ({exc})") from None
    base = data.get("base")
    if base is not None:
        if not isinstance(base, str):
            raise _err("base", base, "expected a file name or a bundled scenario name")
        parent = _read_toml(_base_path(path, base), seen + (path,))
        parent.pop("variants", None)
        parent.pop("tags", None) if "tags" in data else None
        data = _deep_merge(parent, data)
    return data


def _bundled(name: str) -> Path:
    return scenario_dir() / (name if name.endswith(".toml") else name + ".toml")


def _base_path(path: Path, base: str) -> Path:
    """``base`` of the file at ``path``: a file next to it, else a bundled scenario name."""
    beside = (path.parent / base).resolve()
    if beside.exists():
        return beside
    if _bundled(base).exists():
        return _bundled(base).resolve()
    raise _err("base", base, f"neither a file next to '{path}' nor a bundled scenario"
               + did_you_mean(base, list_scenarios(with_variants=False)))


def resolve_path(name_or_path: str | Path) -> tuple[Path, str]:
    """Map ``"conservative:quick"``, a bundled name or a file path to (path, variant)."""
    text = str(name_or_path)
    variant = ""
    p = Path(text)
    if not p.exists() and ":" in text:
        text, variant = text.rsplit(":", 1)
        p = Path(text)
    if p.exists():
        return p, variant
    bundled = _bundled(text)
    if bundled.exists():
        return bundled, variant
    raise ScenarioError(f"scenario '{name_or_path}': not found (neither a file nor a bundled name)"
                        + did_you_mean(str(name_or_path), list_scenarios()))


def load_scenario(
    path: str | Path,
    overrides: Mapping[str, Any] | None = None,
    variant: str | None = None,
) -> Scenario:
    """Read a scenario file (or a bundled name, ``name:variant`` allowed) with overrides.

    ``overrides`` maps dotted keys to values, e.g. ``{"excitation.omega": 8.1}``; they are
    applied after the variant's own overrides and validated like the file itself.
    """
    p, var = resolve_path(path)
    variant = variant if variant is not None else var
    data = _read_toml(p)
    variants = data.get("variants", {})
    if not isinstance(variants, Mapping):
        raise _err("variants", variants, "expected a table of variant tables")
    data.setdefault("name", p.stem)
    if variant:
        if variant not in variants:
            raise _err("variant", variant, "not defined in " + str(p)
                       + (did_you_mean(variant, variants)
                          or (f" (defined: {', '.join(variants)})" if variants else "")))
        table = variants[variant]
        if not isinstance(table, Mapping):
            raise _err(f"variants.{variant}", table, "expected a table")
        data["description"] = variant_description(data, variant)
        for key, value in _flatten(_overrides_of(table)):
            _set_dotted(data, key, value)
        tags = data.get("tags", [])
        if isinstance(tags, list) and variant not in tags:
            data["tags"] = [*tags, variant]
    for key, value in (overrides or {}).items():
        _set_dotted(data, key, value)
    return _build(data, str(p), variant)


def _flatten(table: Mapping, prefix: str = ""):
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        # a variant may set a whole table of engine options or nested keys; flatten all tables
        if isinstance(v, Mapping):
            yield from _flatten(v, key)
        else:
            yield key, v


def _overrides_of(variant_table: Mapping) -> dict:
    # a variant's own "description" describes the variant; it is not an override of the base's
    return {k: v for k, v in variant_table.items() if k != "description"}


def variant_description(data: Mapping[str, Any], variant: str) -> str:
    """What a variant is: its own ``description`` key if it has one, otherwise
    ``"variant of BASE: <its overrides>"`` (``data`` is the scenario file's raw table)."""
    table = data.get("variants", {}).get(variant, {})
    own = table.get("description") if isinstance(table, Mapping) else None
    if isinstance(own, str) and own:
        return own
    overrides = ", ".join(f"{k} = {json.dumps(v)}" for k, v in _flatten(_overrides_of(table)))
    return f"variant of {data.get('name', '?')}: {overrides or 'no overrides'}"


def list_scenarios(with_variants: bool = True) -> list[str]:
    """Names of the bundled scenarios (and ``name:variant`` for each variant)."""
    out = []
    root = scenario_dir()
    for p in sorted(root.rglob("*.toml")):
        rel = p.relative_to(root).with_suffix("").as_posix()
        if rel.startswith("_"):
            continue
        out.append(rel)
        if with_variants:
            try:
                data = tomllib.loads(p.read_text())
            except (tomllib.TOMLDecodeError, OSError):
                continue
            for v in data.get("variants", {}):
                out.append(f"{rel}:{v}")
    return out


def parse_overrides(pairs: list[str] | None) -> dict[str, Any]:
    """CLI ``--set key=value`` pairs; values are parsed as TOML, bare words as strings."""
    out: dict[str, Any] = {}
    for pair in pairs or []:
        if "=" not in pair:
            raise ScenarioError(f"--set '{pair}': expected key=value")
        key, text = pair.split("=", 1)
        key = key.strip()
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        out[key] = value
    return out
