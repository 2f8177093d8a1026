"""What ``pendulab run`` does for each study kind of a scenario (``[study] kind``).

- ``time_history``: simulate on the chosen backend, write ``trajectory.nc`` (and CSV on
  request) and the Fig. 12-style plots;
- ``family``: one run per value of ``study.options.key`` (e.g. ``friction.mu``), overlaid;
- ``solenoid_force`` / ``crank_kinematics``: the actuator figures (Figs. 5 and 7).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from pendulab.options import Option, at_most, check_options, number_list, within
from pendulab.scenario import Scenario, ScenarioError

#: the most runs of a family and the most curves or geometries of a figure study
MAX_MEMBERS = 50


def _family_values(v: list) -> str | None:
    return None if 1 <= len(v) <= MAX_MEMBERS else f"expected 1 to {MAX_MEMBERS} values"


def _texts(v: list) -> str | None:
    ok = len(v) <= MAX_MEMBERS and all(isinstance(x, str) and x.isprintable() for x in v)
    return None if ok else f"expected at most {MAX_MEMBERS} printable strings"


def _variable(v: str) -> str | None:
    from pendulab.trajectory import VARIABLES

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


def run_study(scenario: Scenario, backend: str, outdir: Path, *, csv: bool = False) -> list[Path]:
    kind = scenario.study.kind
    if kind == "time_history":
        return time_history(scenario, backend, outdir, csv=csv)
    if kind == "family":
        return family(scenario, backend, outdir)
    if kind == "solenoid_force":
        from pendulab.actuator_figures import solenoid_force_study

        return solenoid_force_study(scenario, outdir)
    if kind == "crank_kinematics":
        from pendulab.actuator_figures import crank_kinematics_study

        return crank_kinematics_study(scenario, outdir)
    raise ScenarioError(f"scenario key 'study.kind' = {kind!r}: unknown")


def time_history(scenario: Scenario, backend: str, outdir: Path, *,
                 csv: bool = False) -> list[Path]:
    import pendulab
    from pendulab.plots import trajectory_plots
    from pendulab.trajectory import write_trajectory

    ds = pendulab.simulate(scenario, backend=backend)
    paths = [write_trajectory(ds, outdir / "trajectory.nc")]
    if csv:
        paths.append(write_trajectory(ds, outdir / "trajectory.csv"))
    paths += trajectory_plots(ds, outdir)
    return paths


def family(scenario: Scenario, backend: str, outdir: Path) -> list[Path]:
    """One run per value of ``study.options.key``; overlay of ``study.options.variable``."""
    import pendulab
    from pendulab.plots import family_plot
    from pendulab.trajectory import write_trajectory

    opts = scenario.study.options
    key = opts.get("key")
    values = opts.get("values")
    if not isinstance(key, str) or not isinstance(values, list) or not values:
        raise ScenarioError(f"scenario key 'study.options' = {dict(opts)!r}: a family needs "
                            "key = '<scenario key>' and a non-empty list of values")
    labels = list(opts.get("labels", [f"{key} = {v}" for v in values]))
    variable = str(opts.get("variable", "l1"))
    runs = []
    exact = []
    for label, value in zip(labels, values):
        sc = scenario.replace(**{key: value})
        runs.append((label, pendulab.simulate(sc, backend=backend)))
        # the exact stick-slip model holds l1' at exactly 0 in a stick: mark those intervals
        exact.append(sc.friction.model == "stick_slip" and backend == "reference")
    combined = xr.concat([ds for _, ds in runs], dim="member", join="outer",
                         combine_attrs="drop_conflicts")
    combined = combined.assign_coords(member=np.arange(len(runs)))
    combined.attrs["family_key"] = key
    combined.attrs["family_labels"] = "; ".join(labels)
    combined.attrs["member_status"] = "; ".join(ds.attrs["status"] for _, ds in runs)
    paths = [write_trajectory(combined, outdir / "family.nc")]
    paths.append(family_plot(runs, variable, outdir / f"family_{variable}.png",
                             f"{scenario.full_name}: {variable} for {key} ({backend})",
                             exact_stick=exact))
    return paths
