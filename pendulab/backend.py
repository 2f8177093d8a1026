"""The Backend contract, shared option checking and errors.

A backend is any object with ``name``, ``capabilities`` and
``simulate(scenario, *, t_eval=None, initial_state=None) -> xarray.Dataset``. It says what it
cannot do before it starts, by raising :class:`UnsupportedScenario` (a user error, exit code 2).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from pendulab.scenario import Scenario, ScenarioError


class UnsupportedScenario(ScenarioError):
    """The backend cannot represent something the scenario asks for."""


@runtime_checkable
class Backend(Protocol):
    name: str
    capabilities: frozenset[str]

    def simulate(self, scenario: Scenario, *, t_eval=None, initial_state=None): ...


@dataclass(frozen=True)
class Option:
    """One engine option: its type, default and a check (returns an error text or None)."""

    type: type
    default: Any
    check: Any = None
    help: str = ""


def positive(v) -> str | None:
    return None if v > 0 else "must be > 0"


def resolve_options(scenario: Scenario, backend: str,
                    schema: Mapping[str, Option]) -> dict[str, Any]:
    """Validate ``[backends.<backend>]`` against ``schema``; unknown keys are errors."""
    raw = scenario.backend_options(backend)
    out = {}
    for key, value in raw.items():
        if key not in schema:
            raise ScenarioError(f"scenario key 'backends.{backend}.{key}' = {value!r}: unknown "
                                f"option (known: {', '.join(sorted(schema))})")
    for key, opt in schema.items():
        value = raw.get(key, opt.default)
        full = f"backends.{backend}.{key}"
        if opt.type is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if opt.type is not Any and not isinstance(value, opt.type) or (
                opt.type in (int, float) and isinstance(value, bool)):
            raise ScenarioError(f"scenario key '{full}' = {value!r}: expected "
                                f"{opt.type.__name__}")
        if opt.check is not None:
            why = opt.check(value)
            if why:
                raise ScenarioError(f"scenario key '{full}' = {value!r}: {why}")
        out[key] = value
    return out


def output_times(scenario: Scenario, t_eval=None) -> np.ndarray:
    """The sample times: ``t_eval`` or t_start ... t_end every ``dt_output`` (s)."""
    sim = scenario.simulation
    if t_eval is not None:
        t = np.asarray(t_eval, dtype=float)
        if t.ndim != 1 or t.size == 0 or np.any(np.diff(t) <= 0):
            raise ScenarioError("t_eval: expected a non-empty, strictly increasing 1-D array")
        return t
    n = int(round((sim.t_end - sim.t_start) / sim.dt_output))
    return sim.t_start + sim.dt_output * np.arange(n + 1)


def initial_vector(scenario: Scenario, initial_state=None) -> np.ndarray:
    """The 8-vector [l1, l2, phi1, phi2, rates] (m, rad, m/s, rad/s) the run starts from."""
    y0 = np.asarray(scenario.initial_state() if initial_state is None else initial_state,
                    dtype=float)
    if y0.shape != (8,):
        raise ScenarioError(f"initial_state: expected 8 values, got shape {y0.shape}")
    if not np.all(np.isfinite(y0)):
        raise ScenarioError(f"initial_state = {y0.tolist()}: not finite")
    if scenario.rig.connection in ("cable", "none"):
        y0[[1, 5]] = 0.0
    if scenario.rig.connection == "none":
        y0[[3, 7]] = 0.0
    return y0


# what the three multibody engines share (each adds pendulab's force elements on top)
ENGINE_CAPABILITIES = frozenset({
    "sine", "crank_slider_sine", "crank_servo_sine", "solenoid", "switching",
    "coulomb_viscous", "quasi_static_normal_tension", "dynamic_normal_tension",
    "unilateral_cable", "bilateral_cable", "connection_spring", "connection_cable",
    "connection_none",
})


def require_smooth_friction(scenario: Scenario, backend: str, why: str = "") -> None:
    """Refuse, before any work, the friction laws that need the reference's own state
    (stick-slip switching, LuGre bristles): engines carry 'none' and 'coulomb_viscous'."""
    model = scenario.friction.model
    if model not in ("none", "coulomb_viscous"):
        raise UnsupportedScenario(
            f"scenario key 'friction.model' = {model!r}: not supported by the {backend} "
            f"backend ({why + '; ' if why else ''}supported: 'none', 'coulomb_viscous')")
