"""Scenarios written back as TOML: ``pendulab show`` (every resolved key, readable by ``pendulab
run``) and ``pendulab new`` (a commented file that starts from a bundled or local scenario).

TOML is written with ``tomli_w``; floats are written as their shortest round-trip repr, so a
shown scenario read back is equal to the original, key for key.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import typing
from typing import Any

import tomli_w

from pendulab.scenario import _RULE, UNIT, Scenario, to_dict

__all__ = ["scenario_toml", "scenario_template"]

#: keys the loader sets (where the scenario came from); written as a comment, not as keys
_LOADER_KEYS = ("source", "variant")


def scenario_toml(scenario: Scenario) -> str:
    """The resolved ``scenario`` as a TOML document (every key), headed by where it came
    from and its hash; ``pendulab run`` reads it back to the same parameters."""
    data = to_dict(scenario)
    for key in _LOADER_KEYS:
        data.pop(key)
    header = [f"# scenario {scenario.full_name} (resolved by pendulab show; hash {scenario.hash})"]
    if scenario.source:
        header.append(f"# from {scenario.source}")
    return "\n".join(header) + "\n\n" + tomli_w.dumps(data)


def _value(value: Any) -> str:
    """One TOML value as it appears after ``key =``, on one line (tomli_w breaks arrays over
    lines; a commented-out key must stay on its line). Tables do not occur here."""
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


def _field_comments(cls: type) -> dict[str, str]:
    """The source comments of a section's fields: the ``#`` lines just above a field and the
    one at the end of its line (where the units of a field are stated)."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    comments: dict[str, str] = {}
    above: list[str] = []
    for line in source.splitlines()[1:]:
        stripped = line.strip()
        if stripped.startswith("#"):
            above.append(stripped.lstrip("# "))
            continue
        match = re.match(r"(\w+)\s*:[^=]+=.*?(?:#\s*(.*))?$", stripped)
        if match and line.startswith("    ") and not line.startswith("     "):
            text = " ".join([*above, match.group(2) or ""]).strip()
            if text:
                comments[match.group(1)] = text
        above = []
    return comments


def _section_doc(cls: type) -> str:
    doc = inspect.getdoc(cls) or ""
    if doc.startswith(f"{cls.__name__}("):
        return ""  # the signature dataclass writes for a class without a docstring
    return " ".join(doc.split("\n\n", 1)[0].split())


def _field_note(f: dataclasses.Field, default: Any, comment: str) -> str:
    """The default, unit, rule and source comment of one field, for its line."""
    unit = f.metadata.get(UNIT, "")
    rule = f.metadata.get(_RULE)
    # the unit once: after the default, unless the rule's interval already ends with it
    stated = rule is not None and unit and rule.why.endswith(f" {unit}")
    parts = [f"default {_value(default)}" + (f" {unit}" if unit and not stated else "")]
    doc = f.metadata.get("doc")
    if doc:
        parts.append(str(doc))
    if rule is not None:
        parts.append(rule.why)
    if comment:
        parts.append(comment)
    return "; ".join(parts)


def _section_lines(cls: type, values: dict[str, Any], defaults: dict[str, Any],
                   prefix: str) -> list[str]:
    """``[prefix]`` with each of its keys commented out at the base's value (``values``) and
    noted with its default (``defaults``: the default scenario's section), then its inner
    sections."""
    hints = typing.get_type_hints(cls)
    doc = _section_doc(cls)
    lines = ["", *([f"# {doc}"] if doc else []), f"[{prefix}]"]
    inner = []
    comments = _field_comments(cls)
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            inner.append(f)
        elif isinstance(values[f.name], dict):
            lines += _commented_table({f"{prefix}.{f.name}": values[f.name]},
                                      f"{f.name}: a free-form table")
        else:
            note = _field_note(f, defaults[f.name], comments.get(f.name, ""))
            lines.append(f"# {f.name} = {_value(values[f.name])}"
                         + (f"  # {note}" if note else ""))
    for f in inner:
        lines += _section_lines(hints[f.name], values[f.name], defaults[f.name],
                                f"{prefix}.{f.name}")
    return lines


def _commented_table(tables: dict[str, dict[str, Any]], what: str) -> list[str]:
    """``tables`` (dotted name -> content) as commented-out TOML, under a line saying
    ``what`` they are."""
    lines = [f"# {what}"]
    for name, content in tables.items():
        lines.append(f"# [{name}]")
        body = tomli_w.dumps(content).splitlines()
        lines += [f"# {line}" if line else "#" for line in body]
    return lines


def scenario_template(name: str, base: str, scenario: Scenario) -> str:
    """A scenario file named ``name`` that starts from ``base`` (a bundled name or a path, as
    ``base =`` takes it; ``scenario`` is that base loaded): every section with each key
    commented out at the base's value, its default, unit and rule, so that uncommenting a
    line and editing the value is the whole job. It loads as the base until then."""
    values, defaults = to_dict(scenario), to_dict(Scenario())
    hints = typing.get_type_hints(Scenario)
    out = [
        f"# {name}: a pendulab scenario starting from '{base}'",
        f"# ({scenario.description})" if scenario.description else "#",
        "# Every key below is commented out at the base's value; uncomment one to change it.",
        "# Units are SI (m, kg, s, rad, N, A, T). Run it with: pendulab run " + f"{name}.toml",
        "",
        f"base = {_value(base)}",
        f"name = {_value(name)}",
        f"description = {_value('my scenario, from ' + base)}",
        f"# tags = {_value(values['tags'])}",
    ]
    for f in dataclasses.fields(Scenario):
        if dataclasses.is_dataclass(hints[f.name]):
            out += _section_lines(hints[f.name], values[f.name], defaults[f.name], f.name)
    out += ["", "# engine options, one table per backend (pendulab list names the backends)"]
    out += _engine_lines(values["backends"])
    return "\n".join(out) + "\n"


def _engine_lines(chosen: dict[str, dict[str, Any]]) -> list[str]:
    """``[backends.<name>]`` for every registered engine, each option commented out at the
    base's value (or its default) with its default and help; a base's option that an engine
    does not declare is kept as it was."""
    from pendulab.registry import backend_names, get_backend

    lines = []
    for engine in backend_names():
        try:
            schema = type(get_backend(engine)).OPTIONS
        except Exception:  # noqa: BLE001 - a broken plugin must not stop the template
            schema = {}
        own = chosen.get(engine, {})
        if not schema and not own:
            continue
        lines.append(f"# [backends.{engine}]")
        for key, option in schema.items():
            value = own.get(key, option.default)
            note = "; ".join(x for x in (f"default {_value(option.default)}", option.help) if x)
            lines.append(f"# {key} = {_value(value)}  # {note}")
        rest = {k: v for k, v in own.items() if k not in schema}
        lines += [f"# {line}" for line in tomli_w.dumps(rest).splitlines() if line]
    return lines
