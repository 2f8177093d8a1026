"""The documentation pages generated from the code: the scenario reference (every key of
``pendulab/scenario.py`` with its unit, default and rule), each registered engine's options
(``Backend.OPTIONS`` through the registry), the list of bundled scenarios and variants.

Each function returns one page's markdown; nothing here is checked in as a page. The mkdocs
hook (``docs/hooks/site.py``) adds the pages to the site at build time.
"""

from __future__ import annotations

import dataclasses
import inspect
import typing
from typing import Any

from pendulab.options import Option
from pendulab.registry import backend_names, get_backend
from pendulab.scenario import _RULE, UNIT, Scenario, list_scenarios, load_scenario
from pendulab.scenario_toml import _field_comments, _section_doc, _value

__all__ = ["scenario_keys_page", "engine_options_page", "scenario_list_page"]

#: fields the loader fills in: not keys a scenario file writes
_LOADER_FIELDS = ("source", "variant")
#: free-form tables: their keys are documented by their own schema (engines, studies)
_FREE_TABLES = {
    "backends": "one table per engine, `[backends.<name>]`: see [Engine options]"
                "(engine-options.md)",
    "options": "the study's own table: its keys depend on `study.kind` "
               "([scenarios.md](../scenarios.md))",
}


def _cell(text: str) -> str:
    """Text safe inside a markdown table cell."""
    return text.replace("|", "\\|").replace("\n", " ")


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"array of {_type_name(args[0])}"
        return f"array of {len(args)} {_type_name(args[0])}"
    if origin is not None:
        return "table"
    return {float: "number", int: "integer", bool: "true / false", str: "text"}.get(
        tp, getattr(tp, "__name__", str(tp)))


def _rule_text(f: dataclasses.Field) -> str:
    rule = f.metadata.get(_RULE)
    if rule is None:
        return ""
    if rule.choices:
        return "one of " + ", ".join(f"`{c}`" for c in rule.choices)
    return rule.why


def _section_rows(cls: type, default: Any, prefix: str) -> tuple[list[str], list[tuple]]:
    """The rows of one section's table and its inner sections (class, default, prefix)."""
    hints = typing.get_type_hints(cls)
    comments = _field_comments(cls)
    rows, inner = [], []
    for f in dataclasses.fields(cls):
        if f.name in _LOADER_FIELDS:
            continue
        key = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(default, f.name)
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            inner.append((tp, value, key))
            continue
        if f.name in _FREE_TABLES:
            rows.append(f"| `{key}` | table | | `{{}}` | {_FREE_TABLES[f.name]} |")
            continue
        notes = "; ".join(x for x in (_rule_text(f), comments.get(f.name, "")) if x)
        unit = f.metadata.get(UNIT, "")
        rows.append(f"| `{key}` | {_type_name(tp)} | {unit} | `{_cell(_value(value))}` | "
                    f"{_cell(notes)} |")
    return rows, inner


def scenario_keys_page() -> str:
    """Every scenario key, section by section, as the dataclasses declare it."""
    out = [
        "# Scenario keys",
        "",
        "Generated from `pendulab/scenario.py` when the site is built: every key a scenario "
        "file may set, its type, its SI unit, its default (the paper's Fig. 9 set) and the "
        "rule the loader applies. A key not listed here is an error (the message names the "
        "closest keys). Rules that tie two keys together (for example `initial.l1` against "
        "the rig's length) are checked after the per-key rules and are stated in the "
        "section's description. The file format, variants and `base =` are in "
        "[scenarios.md](../scenarios.md).",
        "",
    ]
    queue: list[tuple] = [(Scenario, Scenario(), "")]
    while queue:
        cls, default, prefix = queue.pop(0)
        rows, inner = _section_rows(cls, default, prefix)
        if rows:
            out += [f"## `[{prefix}]`" if prefix else "## Top level", ""]
            doc = _section_doc(cls)
            if doc and prefix:
                out += [doc, ""]
            out += ["| key | type | unit | default | allowed values, meaning |",
                    "|---|---|---|---|---|", *rows, ""]
        queue = inner + queue  # a section's inner sections right after it
    return "\n".join(out)


#: the shared checks of pendulab/options.py, in words
_NAMED_CHECKS = {"positive": "> 0", "non_negative": ">= 0", "fraction": "in (0, 1)"}


#: a value of each type that no option accepts: what a check says about it is its rule
_FAILING = {str: "", list: [], float: -1.0e300, int: -(2**31)}


def _check_text(check: Any, type_: type) -> str:
    """An option's check in words: a shared check by name, a check factory's bounds (read
    from its closure), else the check's own message for a value it rejects."""
    if check is None:
        return ""
    name = getattr(check, "__qualname__", "").split(".<locals>")[0]
    if name in _NAMED_CHECKS:
        return _NAMED_CHECKS[name]
    bounds = inspect.getclosurevars(check).nonlocals if inspect.isfunction(check) else {}
    unit = f" {bounds['unit']}" if bounds.get("unit") else ""
    if name == "within":
        return f"in [{bounds['lo']:g}, {bounds['hi']:g}]{unit}"
    if name == "at_most":
        return f"in (0, {bounds['hi']:g}]{unit}"
    if name == "number_list":
        return (f"{bounds['min_len']} to {bounds['max_len']} numbers in "
                f"[{bounds['lo']:g}, {bounds['hi']:g}]")
    if type_ in _FAILING:
        try:
            return check(_FAILING[type_]) or ""
        except Exception:  # noqa: BLE001 - a check that cannot take the probe states nothing
            return ""
    return ""


def _option_row(key: str, option: Option) -> str:
    default = "none (the scenario's own value)" if option.default is None \
        else f"`{_cell(_value(option.default))}`"
    type_name = "any" if option.type is Any else _type_name(option.type)
    return (f"| `{key}` | {type_name} | {default} | {_cell(option.help)} | "
            f"{_cell(_check_text(option.check, option.type))} |")


def engine_options_page() -> str:
    """Each registered engine's option table (``OPTIONS``) and its accurate settings."""
    out = [
        "# Engine options",
        "",
        "Generated from each registered backend's `OPTIONS` declaration (the registry's entry "
        "points, so a plugin engine appears here too) when the site is built. A scenario sets "
        "them in `[backends.<name>]`; `pendulab run ... --set backends.mujoco.timestep=1e-3` "
        "overrides one. `ACCURATE_OPTIONS` are the settings `pendulab validate` runs an "
        "engine at.",
        "",
    ]
    for name in backend_names():
        backend = get_backend(name)
        cls = type(backend)
        out += [f"## {name}", ""]
        doc = inspect.getdoc(cls) or ""
        if doc:
            out += [" ".join(doc.split("\n\n", 1)[0].split()), ""]
        schema = getattr(cls, "OPTIONS", {}) or {}
        if schema:
            out += ["| option | type | default | meaning | check |", "|---|---|---|---|---|"]
            out += [_option_row(key, option) for key, option in schema.items()]
            out.append("")
        else:
            out += ["No options.", ""]
        accurate = getattr(cls, "ACCURATE_OPTIONS", None)
        if accurate:
            settings = ", ".join(f"`{k} = {_value(v)}`" for k, v in accurate.items())
            out += [f"Accurate settings (`ACCURATE_OPTIONS`): {settings}.", ""]
    return "\n".join(out)


def scenario_list_page() -> str:
    """The bundled scenarios and their variants with their descriptions."""
    out = [
        "# Bundled scenarios",
        "",
        "Generated from the scenario files when the site is built (what `pendulab list` "
        "prints). Run one with `pendulab run NAME` or `pendulab run NAME:VARIANT`; start your "
        "own with `pendulab new mine --from NAME`. What each file reproduces and the choices "
        "it makes are in [scenarios.md](../scenarios.md).",
        "",
        "| scenario | description |",
        "|---|---|",
    ]
    for name in list_scenarios():
        out.append(f"| `{name}` | {_cell(load_scenario(name).description)} |")
    out.append("")
    return "\n".join(out)
