"""The results type every backend returns: an ``xarray.Dataset`` over ``time`` (s).

Variables (SI): generalized coordinates ``l1, l2, phi1, phi2`` and rates ``*_dot``, slider
position ``X0``, world positions ``xM, yM, x1, y1, x2, y2`` (model frame, Y down), cable
tension at M ``tension`` (N), pulley friction tension jump ``friction`` (N), solenoid force
``F_em`` (N, upward on M), mechanical energy ``energy`` (J), and ``slack`` (True where the
cable carries no tension, or where a bilateral model's tension is negative). Attributes:
backend, engine_version, scenario, scenario_hash, pendulab_version, wall_time, status, and
whatever the backend adds. Written as NetCDF (h5netcdf) or CSV, atomically.
"""

from __future__ import annotations

import datetime as _dt
import functools
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pendulab.models import geometry
from pendulab.output import atomic_path
from pendulab.variables import COORDINATES, POSITIONS, RATES, VARIABLES  # noqa: F401 (API)

if TYPE_CHECKING:  # xarray (with pandas) costs seconds to import: loaded where a dataset is made
    import xarray as xr

UNITS = {
    "l1": "m", "l2": "m", "phi1": "rad", "phi2": "rad",
    "l1_dot": "m/s", "l2_dot": "m/s", "phi1_dot": "rad/s", "phi2_dot": "rad/s",
    "X0": "m", "xM": "m", "yM": "m", "x1": "m", "y1": "m", "x2": "m", "y2": "m",
    "tension": "N", "friction": "N", "F_em": "N", "energy": "J", "slack": "1",
    "time": "s",
}
#: what each variable is (the netCDF ``long_name``); model frame: X along the slider line, Y down
LONG_NAMES = {
    "time": "time",
    "l1": "length of the first pendulum (slider pulley O2 to m1)",
    "l2": "extension of the m1-m2 link beyond its rest length l20",
    "phi1": "first pendulum angle from the downward vertical",
    "phi2": "second pendulum angle from the downward vertical",
    "l1_dot": "rate of l1", "l2_dot": "rate of l2",
    "phi1_dot": "angular rate of phi1", "phi2_dot": "angular rate of phi2",
    "X0": "slider (moving pulley O2) position X along the slider line",
    "xM": "counterweight M position X", "yM": "counterweight M position Y (down)",
    "x1": "mass m1 position X", "y1": "mass m1 position Y (down)",
    "x2": "mass m2 position X", "y2": "mass m2 position Y (down)",
    "tension": "cable tension at M",
    "friction": "pulley friction tension jump T_R",
    "F_em": "solenoid force on M (upward)",
    "energy": "mechanical energy",
    "slack": "cable slack (carries no tension)",
    # what backends add (``extra``)
    "l1_ddot": "acceleration of l1",
    "power_friction": "power of the pulley friction",
    "power_damping": "power of the m1-m2 link damping",
    "power_em": "power of the solenoid force",
    "yM_dot": "counterweight M velocity Y (down)",
    "cable_stretch": "engine cable length minus Ln",
}
#: why a run stopped; "budget_exceeded": its wall-clock budget simulation.max_wall_time ran out
STATUSES = ("completed", "l1_lower_bound", "l1_upper_bound", "diverged", "budget_exceeded")


def is_valid_status(status: str) -> bool:
    return status in STATUSES or status.startswith("failed: ")


@functools.cache
def pendulab_version() -> str:
    # cached: the metadata lookup scans sys.path (~0.4 ms), and an engine's one-period runs
    # of a continuation make thousands of Trajectories in one process
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pendulab")
    except PackageNotFoundError:
        return "unknown"


def make_trajectory(
    scenario,
    time: np.ndarray,
    state: np.ndarray,
    *,
    X0: np.ndarray,
    tension: np.ndarray,
    friction: np.ndarray,
    F_em: np.ndarray,
    energy: np.ndarray,
    status: str,
    backend: str,
    engine_version: str,
    wall_time: float,
    positions: dict[str, np.ndarray] | None = None,
    slack: np.ndarray | None = None,
    extra: dict[str, tuple[np.ndarray, str]] | None = None,
    attrs: dict[str, Any] | None = None,
) -> xr.Dataset:
    """Assemble the common Trajectory. ``state`` is (n, 8): coordinates then rates.

    ``positions`` are the engine's own world positions; by default they follow from the
    generalized coordinates through :mod:`pendulab.models.geometry`.
    """
    if not is_valid_status(status):
        raise ValueError(f"invalid status {status!r}")
    time = np.asarray(time, dtype=float)
    state = np.asarray(state, dtype=float).reshape(len(time), 8)
    r = scenario.rig
    data: dict[str, Any] = {}
    for i, name in enumerate((*COORDINATES, *RATES)):
        data[name] = state[:, i]
    data["X0"] = np.asarray(X0, dtype=float)
    if positions is None:
        pos = geometry.positions(state[:, :4].T, X0, r.s, r.Ln, r.l20)
        positions = {k: getattr(pos, k) for k in POSITIONS}
    for k in POSITIONS:
        data[k] = np.asarray(positions[k], dtype=float)
    data["tension"] = np.asarray(tension, dtype=float)
    data["friction"] = np.asarray(friction, dtype=float)
    data["F_em"] = np.asarray(F_em, dtype=float)
    data["energy"] = np.asarray(energy, dtype=float)
    data["slack"] = (np.asarray(slack, dtype=bool) if slack is not None
                     else np.asarray(tension) < 0)
    import xarray as xr

    ds = xr.Dataset({k: ("time", v) for k, v in data.items()}, coords={"time": time})
    for k, (v, unit) in (extra or {}).items():
        ds[k] = ("time", np.asarray(v))
        ds[k].attrs["units"] = unit
    for k in ds.variables:
        if k in UNITS:
            ds[k].attrs["units"] = UNITS[k]
        # an engine's own extra variable without an entry is named by its variable name
        ds[k].attrs["long_name"] = LONG_NAMES.get(str(k), str(k))
    ds.attrs.update(
        backend=backend,
        engine_version=engine_version,
        scenario=scenario.full_name,
        scenario_hash=scenario.hash,
        pendulab_version=pendulab_version(),
        wall_time=float(wall_time),
        status=status,
        created=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        friction_model=scenario.friction.model,
        cable_speed=scenario.friction.cable_speed,
        normal_tension=scenario.friction.normal_tension,
        connection=scenario.rig.connection,
        cable=scenario.rig.cable,
    )
    ds.attrs.update(attrs or {})
    return ds


def position_error(a: xr.Dataset, b: xr.Dataset) -> float:
    """Largest world-position error (m) of M, m1 and m2 between two trajectories over their
    common leading samples."""
    n = min(a.time.size, b.time.size)
    err = 0.0
    for x, y in (("xM", "yM"), ("x1", "y1"), ("x2", "y2")):
        e = np.hypot(a[x].values[:n] - b[x].values[:n], a[y].values[:n] - b[y].values[:n])
        err = max(err, float(np.max(e)))
    return err




def write_trajectory(ds: xr.Dataset, path: str | Path) -> Path:
    """Write ``.nc`` (h5netcdf) or ``.csv`` atomically: temporary file, then rename."""
    path = Path(path)
    with atomic_path(path) as tmp:
        if path.suffix == ".csv":
            df = ds.to_dataframe()
            with open(tmp, "w") as fh:
                for k, v in ds.attrs.items():
                    fh.write(f"# {k}: {v}\n")
                df.to_csv(fh)
        else:
            from pendulab.netcdf_meta import check_metadata

            out = check_metadata(ds.copy(), path.name)
            for k in out.data_vars:
                if out[k].dtype == bool:
                    out[k] = out[k].astype("u1")
                    out[k].attrs["dtype"] = "bool"
            out.to_netcdf(tmp, engine="h5netcdf")
    return path


def read_trajectory(path: str | Path) -> xr.Dataset:
    import xarray as xr

    ds = xr.load_dataset(path, engine="h5netcdf")
    for k in ds.data_vars:
        if ds[k].attrs.get("dtype") == "bool":
            ds[k] = ds[k].astype(bool)
    return ds
