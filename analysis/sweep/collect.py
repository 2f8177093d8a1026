"""A store's finished points as one :class:`xarray.Dataset` along ``point``."""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING, Any

import numpy as np

from pendulab.netcdf_meta import coordinate_name, parameter_attrs

from .errors import SweepError
from .store import MANIFEST_NAME, STORE_FORMAT, AttrValue, PointStore

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["collect"]


def _stack(
    arrays: list[np.ndarray | None], name: str
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Stack per-point arrays along a new first axis, padding ragged ones with NaN.

    Returns (stacked, count along the array's first axis or None for scalars, full shapes or
    None when only the first axis is ragged).
    """
    present = [a for a in arrays if a is not None]
    ndims = {a.ndim for a in present}
    if len(ndims) != 1:
        raise SweepError(f"data {name!r} has different numbers of dimensions across points")
    ndim = ndims.pop()
    shapes = {a.shape for a in present}
    if len(shapes) == 1 and len(present) == len(arrays):
        return np.stack(present), None, None
    dtype = np.result_type(*present)
    if dtype.kind not in "fc":
        if dtype.kind not in "biu":
            raise SweepError(f"data {name!r} is ragged or missing somewhere and not numeric")
        dtype = np.dtype(np.float64)  # NaN padding needs a float
    full = tuple(max(s[j] for s in shapes) for j in range(ndim))
    out = np.full((len(arrays), *full), np.nan, dtype=dtype)
    shape_arr = np.zeros((len(arrays), ndim), dtype=np.int64)
    for i, a in enumerate(arrays):
        if a is not None:
            out[(i, *(slice(0, n) for n in a.shape))] = a
            shape_arr[i] = a.shape
    if ndim == 0:
        return out, None, None
    trailing_ragged = len({s[1:] for s in shapes}) > 1
    return out, shape_arr[:, 0], (shape_arr if trailing_ragged else None)


def _attr_column(values: list[AttrValue | None]) -> np.ndarray:
    present = [v for v in values if v is not None]
    if any(isinstance(v, str) for v in present):
        return np.array(["" if v is None else str(v) for v in values])
    if len(present) == len(values) and all(isinstance(v, int) for v in present):
        return np.array(values, dtype=np.int64)
    return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)


def collect(store: str | os.PathLike[str]) -> xr.Dataset:
    """Gather the finished points of a store into a Dataset along ``point`` (sweep index order).

    Coordinates: ``point`` (sweep index), ``chain``, ``step`` (position in its chain) and each
    parameter, named without dots (``excitation.omega`` -> ``excitation_omega``, the key in
    its ``scenario_key`` attribute, see :mod:`pendulab.netcdf_meta`), with long_name and
    units. Variables: each data array (ragged ones NaN-padded, with ``{key}_count``, the
    length of its first axis, and ``{key}_shape`` when later axes are ragged too), each attr
    (missing: NaN or ""), and ``final_state``; the point function's caller gives these their
    long_name and units (:func:`pendulab.netcdf_meta.annotate`). ``attrs["n_points_total"]``
    tells a partial store from a complete one.
    """
    import xarray as xr

    st = PointStore(store)
    manifest = st.read_manifest()
    if manifest is None:
        raise SweepError(f"{st.root} holds no sweep (no {MANIFEST_NAME})")
    points = [st.read_point(i) for i in sorted(st.finished())]
    n_total = sum(len(c) for c in manifest["chains"])
    param_names: list[str] = manifest["param_names"]

    coords: dict[str, Any] = {
        "point": ("point", np.array([p.index for p in points], dtype=np.int64),
                  {"long_name": "sweep point index", "units": "1"}),
        "chain": ("point", np.array([p.chain for p in points], dtype=np.int64),
                  {"long_name": "continuation chain (e.g. the up and down passes)",
                   "units": "1"}),
        "step": ("point", np.array([p.step for p in points], dtype=np.int64),
                 {"long_name": "position of the point in its chain", "units": "1"}),
    }
    for name in param_names:
        coords[coordinate_name(name)] = ("point", np.array([p.params[name] for p in points]),
                                         parameter_attrs(name))
    variables: dict[str, Any] = {}

    def put(name: str, value: Any) -> None:
        if name in variables or name in coords:
            raise SweepError(f"name {name!r} is used twice (parameter, data, attr or count)")
        variables[name] = value

    data_keys = sorted({k for p in points for k in p.result.data})
    for key in data_keys:
        arrays = [p.result.data.get(key) for p in points]
        stacked, count, shapes = _stack(arrays, key)
        named = next((p.result.dims[key] for p in points if key in p.result.dims), None)
        dims = named or tuple(f"{key}_dim_{j}" for j in range(stacked.ndim - 1))
        put(key, (("point", *dims), stacked))
        if count is not None:
            put(f"{key}_count", ("point", count, {"long_name": f"length of {key} along its "
                                                  "first axis (the rest is NaN padding)",
                                                  "units": "1"}))
        if shapes is not None:
            put(f"{key}_shape", (("point", f"{key}_axis"), shapes,
                                 {"long_name": f"shape of {key} at each point", "units": "1"}))
    for key in sorted({k for p in points for k in p.result.attrs}):
        put(key, ("point", _attr_column([p.result.attrs.get(key) for p in points])))
    if any(p.result.final_state is not None for p in points):
        stacked, _, _ = _stack([p.result.final_state for p in points], "final_state")
        dims = tuple(f"state_dim_{j}" for j in range(stacked.ndim - 1))
        put("final_state", (("point", *dims), stacked,
                             {"long_name": "state at the end of the point's run (the next "
                                           "point's start)", "units": "SI (per state)"}))

    attrs = {
        "sweep_format": STORE_FORMAT,
        "param_names": json.dumps(param_names),
        "context_hash": manifest.get("context_hash") or "",
        "n_points_total": n_total,
        "n_points_finished": len(points),
    }
    try:
        return xr.Dataset(variables, coords=coords, attrs=attrs)
    except ValueError as exc:  # e.g. two data arrays name one dim with different sizes
        raise SweepError(f"cannot build the dataset of {st.root}: {exc}") from exc
