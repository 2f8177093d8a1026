"""What each study kind accepts in ``[study.options]``: one schema per kind, checked once when
the scenario loads (:func:`check_study_options`), so a bad option is refused before any work.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from pendulab.errors import ScenarioError
from pendulab.options import Option, at_most, check_options, number_list, within
from pendulab.variables import VARIABLES

if TYPE_CHECKING:
    from pendulab.scenario import Scenario

__all__ = ["MAX_MEMBERS", "STUDY_OPTIONS", "check_study_options"]

#: the most runs of a family and the most curves or geometries of a figure study
MAX_MEMBERS = 50


def _family_values(v: list) -> str | None:
    return None if 1 <= len(v) <= MAX_MEMBERS else f"expected 1 to {MAX_MEMBERS} values"


def _texts(v: list) -> str | None:
    ok = len(v) <= MAX_MEMBERS and all(isinstance(x, str) and x.isprintable() for x in v)
    return None if ok else f"expected at most {MAX_MEMBERS} printable strings"


def _variable(v: str) -> str | None:
    return None if v in VARIABLES else "must be one of " + ", ".join(VARIABLES)


def _interval(v: list) -> str | None:
    why = number_list(-10.0, 10.0, min_len=2, max_len=2)(v)
    return why or (None if v[0] < v[1] else "expected [min, max] with min < max")


def _geometries(v: list) -> str | None:
    if not 1 <= len(v) <= MAX_MEMBERS:
        return f"expected 1 to {MAX_MEMBERS} geometry tables"
    known = {"name", "crank", "rod", "x0", "y0", "y2", "f0", "omega", "theta", "branch",
             "alpha0"}
    for i, g in enumerate(v):
        if not isinstance(g, Mapping):
            return f"geometry[{i}]: expected a table"
        for k, x in g.items():
            if k not in known:
                return f"geometry[{i}].{k}: unknown key (known: {', '.join(sorted(known))})"
            if k == "name":
                if not (isinstance(x, str) and x.isprintable()):
                    return f"geometry[{i}].name: expected printable text"
            elif k == "branch":
                if x not in (1, -1) or isinstance(x, bool):
                    return f"geometry[{i}].branch: must be 1 or -1"
            elif isinstance(x, bool) or not isinstance(x, (int, float)) or abs(x) > 1e3:
                return f"geometry[{i}].{k}: expected a number in [-1000, 1000]"
        if "omega" in g and not g["omega"] > 0:
            return f"geometry[{i}].omega: must be > 0"
    return None


#: each study kind's ``[study.options]``; a default None means "the scenario's own value"
STUDY_OPTIONS: dict[str, dict[str, Option]] = {
    "time_history": {},
    "family": {
        "key": Option(str, "", None, "the scenario key that varies"),
        "values": Option(list, [], _family_values, "its values, one run each"),
        "labels": Option(list, None, _texts, "legend labels, one per value"),
        "variable": Option(str, "l1", _variable, "the Trajectory variable overlaid"),
    },
    "solenoid_force": {
        "distances": Option(list, None, number_list(1e-4, 1.0, max_len=MAX_MEMBERS),
                            "coil centre distances d (m)"),
        "magnet_outer_diameters": Option(list, None,
                                         number_list(1e-4, 1.0, max_len=MAX_MEMBERS),
                                         "magnet outer diameters (m)"),
        "turns": Option(list, None, number_list(1.0, 1e6, max_len=MAX_MEMBERS), "coil turns"),
        "currents": Option(list, None, number_list(0.0, 1e4, max_len=MAX_MEMBERS),
                           "coil currents (A)"),
        "x_range": Option(list, [-0.12, 0.12], _interval, "plunger positions [min, max] (m)"),
        "points": Option(int, 481, within(2, 100_000), "samples per curve"),
        "compare_exact": Option(bool, True, None, "dash the exact off-axis model over it"),
    },
    "crank_kinematics": {
        "periods": Option(float, 3.0, at_most(1000.0), "excitation periods shown"),
        "samples": Option(int, 900, within(2, 1_000_000), "samples over them"),
        "geometry": Option(list, None, _geometries, "crank geometries (tables)"),
    },
}

#: scenario keys a solenoid study's families set, checked by the scenario's own rules
_SOLENOID_FAMILY_KEYS = {"distances": "coils.distance",
                         "magnet_outer_diameters": "coils.magnet.outer_diameter",
                         "turns": "coils.coil.turns", "currents": "coils.current"}


def check_study_options(scenario: Scenario) -> dict[str, Any]:
    """The study's options checked against :data:`STUDY_OPTIONS` (and, for a family or a
    solenoid study, every value against the scenario key it sets); raises
    :class:`ScenarioError` naming the key."""
    study = scenario.study
    raw = dict(study.options)
    opts = check_options(raw, STUDY_OPTIONS[study.kind], "study.options")
    plain = {"study.kind": "time_history", "study.options": {}}
    if study.kind == "family":
        if not opts["key"] or not opts["values"]:
            raise ScenarioError(f"scenario key 'study.options' = {raw!r}: a family needs "
                                "key = '<scenario key>' and a non-empty list of values")
        if opts["key"].split(".")[0] == "study":
            raise ScenarioError(f"scenario key 'study.options.key' = {opts['key']!r}: a family "
                                "varies the rig or the run, not the study")
        for i, value in enumerate(opts["values"]):
            _check_member(scenario, plain, opts["key"], value, f"study.options.values[{i}]")
        if raw.get("labels") is not None and len(raw["labels"]) != len(opts["values"]):
            raise ScenarioError(f"scenario key 'study.options.labels' = {raw['labels']!r}: "
                                f"expected {len(opts['values'])} labels, one per value")
    if study.kind == "solenoid_force":
        for name, key in _SOLENOID_FAMILY_KEYS.items():
            for i, value in enumerate(raw.get(name) or []):
                _check_member(scenario, {**plain, "coils.enabled": True}, key, value,
                              f"study.options.{name}[{i}]")
    return opts


def _check_member(scenario: Scenario, plain: dict, key: str, value: Any, where: str) -> None:
    try:
        scenario.replace(**plain, **{key: value})
    except ScenarioError as exc:
        raise ScenarioError(f"scenario key '{where}' = {value!r}: {exc}") from None
