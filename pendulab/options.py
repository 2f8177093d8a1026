"""Option tables: the schema of a free-form scenario table (``[backends.<name>]``, a study's
``[study.options]``) and its checking.

Each :class:`Option` states its type, default and rule beside its name; :func:`check_options`
applies them once: unknown keys are errors, numbers must be finite (``allow_inf`` where an
infinite value means "unbounded"), integers integral and within ``INT_LIMIT``, every number in
a list finite, and then the option's own ``check``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from pendulab.errors import ScenarioError, did_you_mean

if TYPE_CHECKING:
    from pendulab.scenario import Scenario

__all__ = ["INT_LIMIT", "Option", "at_most", "check_options", "fraction", "non_negative",
           "number_list", "positive", "resolve_options", "within"]

#: the largest integer option (a C int: engines pass counts to C code)
INT_LIMIT = 2**31 - 1


@dataclass(frozen=True)
class Option:
    """One option: its type, default and a check (returns an error text or None).

    ``allow_inf``: an infinite float is a meaningful value (e.g. "no largest step");
    ``default`` None: the option has no default (its consumer falls back on its own).
    """

    type: type
    default: Any
    check: Callable[[Any], str | None] | None = None
    help: str = ""
    allow_inf: bool = False


def positive(v) -> str | None:
    return None if v > 0 else "must be > 0"


def non_negative(v) -> str | None:
    return None if v >= 0 else "must be >= 0"


def fraction(v) -> str | None:
    return None if 0 < v < 1 else "must lie in (0, 1)"


def within(lo: float, hi: float, unit: str = "") -> Callable[[Any], str | None]:
    """A check: the value lies in [lo, hi]."""
    def check(v) -> str | None:
        suffix = f" {unit}" if unit else ""
        return None if lo <= v <= hi else f"must lie in [{lo:g}, {hi:g}]{suffix}"
    return check


def at_most(hi: float, unit: str = "") -> Callable[[Any], str | None]:
    """A check: 0 < value <= hi."""
    def check(v) -> str | None:
        return None if 0 < v <= hi else f"must lie in (0, {hi:g}]{' ' + unit if unit else ''}"
    return check


def number_list(lo: float = -math.inf, hi: float = math.inf, *, min_len: int = 1,
                max_len: int = 1000) -> Callable[[Any], str | None]:
    """A check: a list of ``min_len`` to ``max_len`` numbers, each in [lo, hi]."""
    def check(values) -> str | None:
        if not min_len <= len(values) <= max_len:
            return f"expected {min_len} to {max_len} numbers"
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                return f"expected numbers (got {v!r})"
            if not lo <= v <= hi:
                return f"every value must lie in [{lo:g}, {hi:g}] (got {v!r})"
        return None
    return check


def _finite_numbers(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, (list, tuple)):
        return all(_finite_numbers(v) for v in value)
    if isinstance(value, Mapping):
        return all(_finite_numbers(v) for v in value.values())
    return True


def check_options(raw: Mapping[str, Any], schema: Mapping[str, Option], prefix: str
                  ) -> dict[str, Any]:
    """``raw`` checked against ``schema``, defaults filled in; ``prefix`` is the table's
    dotted key (``"backends.mujoco"``) for the messages. Raises :class:`ScenarioError`."""
    for key, value in raw.items():
        if key not in schema:
            raise ScenarioError(f"scenario key '{prefix}.{key}' = {value!r}: unknown "
                                f"option (known: {', '.join(sorted(schema)) or 'none'})"
                                + did_you_mean(key, schema))
    out = {}
    for key, opt in schema.items():
        if key not in raw and opt.default is None:
            continue  # no default: the consumer falls back to the scenario's own value
        value = raw.get(key, opt.default)
        full = f"{prefix}.{key}"

        def fail(why: str, value: Any = value, full: str = full) -> ScenarioError:
            return ScenarioError(f"scenario key '{full}' = {value!r}: {why}")

        if opt.type is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if opt.type is int and isinstance(value, float) and math.isfinite(value) \
                and value.is_integer():
            value = int(value)
        if opt.type is not Any and not isinstance(value, opt.type) or (
                opt.type in (int, float) and isinstance(value, bool)):
            raise fail(f"expected {opt.type.__name__}")
        if isinstance(value, float) and math.isinf(value) and opt.allow_inf:
            pass
        elif not _finite_numbers(value):
            raise fail("expected finite numbers" if isinstance(value, (list, tuple, Mapping))
                       else "expected a finite number")
        if opt.type is int and abs(value) > INT_LIMIT:
            raise fail(f"must lie in [-{INT_LIMIT}, {INT_LIMIT}]")
        if opt.check is not None:
            why = opt.check(value)
            if why:
                raise fail(why)
        out[key] = value
    return out


def resolve_options(scenario: Scenario, backend: str,
                    schema: Mapping[str, Option]) -> dict[str, Any]:
    """Validate ``[backends.<backend>]`` against ``schema``; unknown keys are errors."""
    return check_options(scenario.backend_options(backend), schema, f"backends.{backend}")
