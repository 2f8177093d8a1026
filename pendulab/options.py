"""Engine options: the schema of a ``[backends.<name>]`` scenario table and its checking."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pendulab.scenario import Scenario, ScenarioError, did_you_mean


@dataclass(frozen=True)
class Option:
    """One engine option: its type, default and a check (returns an error text or None)."""

    type: type
    default: Any
    check: Any = None
    help: str = ""


def positive(v) -> str | None:
    return None if v > 0 else "must be > 0"


def non_negative(v) -> str | None:
    return None if v >= 0 else "must be >= 0"


def resolve_options(scenario: Scenario, backend: str,
                    schema: Mapping[str, Option]) -> dict[str, Any]:
    """Validate ``[backends.<backend>]`` against ``schema``; unknown keys are errors."""
    raw = scenario.backend_options(backend)
    out = {}
    for key, value in raw.items():
        if key not in schema:
            raise ScenarioError(f"scenario key 'backends.{backend}.{key}' = {value!r}: unknown "
                                f"option (known: {', '.join(sorted(schema))})"
                                + did_you_mean(key, schema))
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
