"""The settings an engine runs at in a validation: its ``ACCURATE_OPTIONS`` with the user's
test-only overrides on top (as :func:`.suite.run_validation` runs it), resolved against the
engine's option declarations, and a short label of them for tables and figure legends.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

__all__ = ["EngineSettings", "validation_overrides", "engine_settings"]


@dataclass(frozen=True)
class EngineSettings:
    """``options``: every resolved option of ``backend``; ``shown``: the keys that say how it
    ran (those of its ACCURATE_OPTIONS and of the overrides; for the reference its
    integrator and tolerances); ``units``: the unit of each scalar option, where its
    declaration's help text gives one in parentheses."""

    backend: str
    options: dict[str, Any]
    shown: tuple[str, ...]
    units: dict[str, str]

    @property
    def label(self) -> str:
        """``timestep 0.0001 s, integrator RK4``."""
        return _label(self.options, self.shown, self.units) or "defaults"

    @property
    def rest_label(self) -> str:
        """The options not in :attr:`label` (their defaults), in the same form."""
        rest = tuple(k for k in self.options if k not in self.shown)
        return _label(self.options, rest, self.units)


def validation_overrides(backend: str, test: dict[str, Any] | None = None) -> dict[str, Any]:
    """The dotted overrides a validation applies to the scenario for ``backend``: its
    ``ACCURATE_OPTIONS`` as ``backends.<backend>.<key>``, then ``test`` (the user's
    test-only overrides) on top."""
    from pendulab.validation.convergence import accurate_options

    acc = {f"backends.{backend}.{k}": v for k, v in accurate_options(backend).items()}
    return {**acc, **(test or {})}


def _value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return str(v)


def _label(options: dict[str, Any], keys, units: dict[str, str]) -> str:
    return ", ".join(f"{k} {_value(options[k])}" + (f" {units[k]}" if units.get(k) else "")
                     for k in keys)


def _units(backend: str, options: dict[str, Any]) -> dict[str, str]:
    from pendulab.registry import get_backend

    try:
        decl = dict(getattr(get_backend(backend), "OPTIONS", None) or {})
    except ImportError:  # a backend whose engine does not import declares nothing
        decl = {}
    out = {}
    for k, v in options.items():
        m = re.search(r"\(([A-Za-z/ ]{1,6})\)", getattr(decl.get(k), "help", "") or "")
        if m and isinstance(v, int | float) and not isinstance(v, bool) and m.group(1) != "-":
            out[k] = m.group(1)
    return out


def engine_settings(scenario, backend: str, test: dict[str, Any] | None = None
                    ) -> EngineSettings:
    """The settings ``backend`` runs at on ``scenario`` in a validation with test-only
    overrides ``test`` (see the module docstring). The reference's settings are the
    scenario's ``simulation.integrator``, ``.rtol`` and ``.atol`` (dimensionless)."""
    from pendulab.registry import get_backend
    from pendulab.validation.convergence import accurate_options

    test = dict(test or {})
    if backend == "reference":
        sim = (scenario.replace(**test) if test else scenario).simulation
        opts = {"integrator": sim.integrator, "rtol": sim.rtol, "atol": sim.atol}
        return EngineSettings(backend, opts, tuple(opts), {})
    acc = accurate_options(backend)
    own = {k.split(".", 2)[2]: v for k, v in test.items()
           if k.startswith(f"backends.{backend}.")}
    ov = validation_overrides(backend, test)
    try:
        opts = dict(get_backend(backend).check(scenario.replace(**ov) if ov else scenario))
    except Exception:  # an engine that refuses the scenario: what was asked of it
        opts = {**acc, **own}
    shown = tuple(k for k in opts if k in acc or k in own)
    return EngineSettings(backend, opts, shown, _units(backend, opts))
