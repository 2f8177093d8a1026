"""What ``pendulab continuation`` writes: ``branch.nc`` (one orbit per ``point``) and
``bifurcations.json``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from pendulab.netcdf_meta import key_units
from pendulab.output import write_text_atomic
from pendulab.trajectory import COORDINATES, RATES

from .rig import RigContinuation

__all__ = ["branch_dataset", "write_bifurcations", "parameter_units"]


def parameter_units(key: str) -> str:
    """The units of a scenario key (SI): :func:`pendulab.netcdf_meta.key_units`."""
    return key_units(key)


def branch_dataset(run: RigContinuation, *, scenario_name: str,
                   scenario_hash: str) -> xr.Dataset:
    """The branch as a Dataset: the parameter, the state at phase 0, the multipliers (real and
    imaginary parts) and stability of every orbit, with long_name and units."""
    b = run.branch
    names = [*COORDINATES, *RATES]
    units = [("m" if c.startswith("l") else "rad") for c in COORDINATES] + [
        ("m/s" if c.startswith("l") else "rad/s") for c in COORDINATES]
    data = {"param": (("point",), b.p, {"long_name": f"continuation parameter {run.key}",
                                         "units": parameter_units(run.key)})}
    for j, (name, unit) in enumerate(zip(names, units, strict=True)):
        data[name] = (("point",), b.y[:, j], {"long_name": f"{name} of the orbit at phase 0 "
                                              "(t = 0 mod k T)", "units": unit})
    data["multiplier_real"] = (("point", "multiplier"), b.multipliers.real,
                               {"long_name": "Floquet multiplier, real part (by decreasing "
                                "modulus)", "units": "1"})
    data["multiplier_imag"] = (("point", "multiplier"), b.multipliers.imag,
                               {"long_name": "Floquet multiplier, imaginary part", "units": "1"})
    data["stable"] = (("point",), b.stable.astype(np.int8),
                      {"long_name": "orbit linearly stable (all |multipliers| <= 1)",
                       "units": "1"})
    attrs = {"scenario": scenario_name, "scenario_hash": scenario_hash, "parameter": run.key,
             "period_multiple": b.period, "status": b.status, "message": b.message,
             "seed": run.seed, "rtol": run.rtol, "atol": run.atol, "wall_s": run.wall_s,
             "n_rhs": run.n_rhs, "backend": run.backend, "orbits_resumed": run.resumed}
    coords = {"point": ("point", np.arange(b.p.size),
                        {"long_name": "orbit index along the branch", "units": "1"}),
              "multiplier": ("multiplier", np.arange(b.multipliers.shape[1]),
                             {"long_name": "multiplier index, by decreasing modulus",
                              "units": "1"})}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_bifurcations(run: RigContinuation, path: Path) -> Path:
    """``bifurcations.json``: a list of {kind, param, multipliers [[re, im], ...], ...}."""
    items = [dict(b.to_dict(), parameter=run.key) for b in run.branch.bifurcations]
    return write_text_atomic(path, json.dumps(items, indent=2) + "\n")
