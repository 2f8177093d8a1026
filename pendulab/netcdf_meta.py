"""What every netCDF output says about its variables: ``long_name`` and ``units`` (CF
conventions) on every data variable and coordinate, and coordinate names without dots.

A scenario key swept or continued in (``excitation.omega``) becomes the coordinate
``excitation_omega`` (:func:`coordinate_name`; a dot in a netCDF name breaks tools that read
``a.b`` as an attribute access), with the key kept in its ``scenario_key`` attribute and the
key's unit (:func:`key_units`). This module imports nothing from the package.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["KEY_UNITS", "annotate", "check_metadata", "coordinate_name", "key_coordinate",
           "key_long_name", "key_units", "missing_metadata", "parameter_attrs"]

#: units of the scenario keys one sweeps or continues in (SI; the others: docs/scenarios.md)
KEY_UNITS = {"excitation.omega": "rad/s", "excitation.f0": "m", "excitation.theta": "rad",
             "rig.k": "N/m", "rig.c": "N s/m", "rig.M": "kg", "rig.m1": "kg", "rig.m2": "kg",
             "rig.s": "m", "rig.Ln": "m", "rig.l20": "m", "rig.g": "m/s^2",
             "friction.eps": "m/s", "friction.mu": "1", "friction.d": "N s/m"}
#: what the usual keys are, for axis labels and long names
KEY_NAMES = {"excitation.omega": "excitation frequency omega",
             "excitation.f0": "excitation amplitude f0",
             "excitation.theta": "excitation phase theta",
             "rig.k": "m1-m2 link stiffness k", "rig.c": "m1-m2 link damping c",
             "rig.M": "counterweight mass M", "rig.m1": "mass m1", "rig.m2": "mass m2",
             "rig.Ln": "cable length Ln", "friction.eps": "friction regularisation eps",
             "friction.mu": "pulley friction coefficient mu",
             "friction.d": "pulley viscous friction d"}


def coordinate_name(key: str) -> str:
    """The netCDF name of a scenario key: its dots as underscores."""
    return key.replace(".", "_")


def key_units(key: str) -> str:
    """The units of a scenario key (SI); "SI (docs/scenarios.md)" for a key not tabulated."""
    return KEY_UNITS.get(key, "SI (docs/scenarios.md)")


def key_long_name(key: str) -> str:
    """A readable name of a scenario key (the key itself when not tabulated)."""
    return KEY_NAMES.get(key, f"scenario key {key}")


def parameter_attrs(key: str) -> dict[str, str]:
    """The attributes of a scenario key's coordinate: long_name, units and the key."""
    return {"long_name": key_long_name(key), "units": key_units(key), "scenario_key": key}


def key_coordinate(ds, key: str):
    """The coordinate of scenario key ``key`` in ``ds``: ``coordinate_name(key)``, or ``key``
    itself in a file written before the rename."""
    name = coordinate_name(key)
    return ds[name] if name in ds.variables else ds[key]


def annotate(ds, table: Mapping[str, tuple[str, str]]) -> Any:
    """Set ``long_name`` and ``units`` from ``table`` (name -> (long_name, units)) on every
    variable of ``ds`` the table names and that lacks them; returns ``ds`` (changed in
    place)."""
    for name in ds.variables:
        if name in table:
            long_name, units = table[name]
            ds[name].attrs.setdefault("long_name", long_name)
            ds[name].attrs.setdefault("units", units)
    return ds


def missing_metadata(ds) -> list[str]:
    """The variables (coordinates included) of ``ds`` without ``long_name`` or ``units``."""
    return [str(n) for n in ds.variables
            if not ({"long_name", "units"} <= set(ds[n].attrs))]


def check_metadata(ds, what: str) -> Any:
    """``ds`` unchanged, or ValueError (a bug: a writer that forgot a variable's metadata)
    naming the variables without ``long_name``/``units`` and the dots in names."""
    missing = missing_metadata(ds)
    dotted = [str(n) for n in ds.variables if "." in str(n)]
    if missing or dotted:
        raise ValueError(f"{what}: variables without long_name/units: {missing}; "
                         f"names with dots: {dotted}")
    return ds
