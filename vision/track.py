"""Track the rig's markers through a video and derive the pendulum's coordinates.

``track_video`` reads a video with OpenCV, detects every marker in every frame
(:mod:`pendulab.vision.detect`), maps pixels to model metres with a calibration
(:mod:`pendulab.vision.calibration`) and returns an ``xarray.Dataset`` over ``time`` (s, frame i
at ``i / fps`` from the video's own frame rate) with

- ``u_<m>, v_<m>`` (px), ``found_<m>`` (bool), ``area_<m>`` (px^2) for each marker ``<m>`` of
  ``slider, m1, m2``;
- model-frame positions ``x_slider, y_slider, x1, y1, x2, y2`` (m; O on the slider line, X right,
  Y down) when a calibration is given;
- derived ``X0 = x_slider``, ``l1 = |r1 - r_slider|``, ``phi1 = atan2(x1 - x_slider, y1 -
  y_slider)``, ``L2 = |r2 - r1|``, ``phi2 = atan2(x2 - x1, y2 - y1)``, ``l2 = L2 - l20`` (m, rad).
  The angles do not depend on the scale, so without a calibration they are computed from pixels
  and the lengths are left out.

A marker not found in a frame (hidden, out of view, outside its thresholds) is NaN there with
``found_<m> = False``; it never stops the track. Only a marker found in *no* frame is an error.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import xarray as xr
from numpy.typing import NDArray

from pendulab.output import atomic_path

from .calibration import Calibration, load_calibration
from .detect import detect_frame
from .markers import MarkerSet, VisionError, load_markers

__all__ = [
    "derive_coordinates",
    "read_video",
    "summarize",
    "track_main",
    "track_video",
    "write_tracks",
]

# Model-frame variable names per marker (the Trajectory's x1, y1, x2, y2 naming).
_XY_NAMES = {"slider": ("x_slider", "y_slider"), "m1": ("x1", "y1"), "m2": ("x2", "y2")}


def _version() -> str:
    from pendulab import __version__

    return __version__


def read_video(path: str | Path) -> tuple[float, int, Iterator[NDArray[np.uint8]]]:
    """Open a video with OpenCV: ``(fps, frame-count estimate, iterator of BGR frames)``.

    Raises:
        VisionError: the file is missing, cannot be decoded, has no frames or no frame rate.
    """
    p = Path(path)
    if not p.exists():
        raise VisionError(f"video {str(p)!r} does not exist")
    if not p.is_file():
        raise VisionError(f"video {str(p)!r} is not a file")
    cap = cv2.VideoCapture(str(p))
    if not cap.isOpened():
        cap.release()
        raise VisionError(f"video {str(p)!r} cannot be opened as a video (unknown format?)")
    fps = float(cap.get(cv2.CAP_PROP_FPS))
    count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, first = cap.read()
    if not ok or first is None:
        cap.release()
        raise VisionError(f"video {str(p)!r} has no decodable frames")
    if not (math.isfinite(fps) and fps > 0):
        cap.release()
        raise VisionError(f"video {str(p)!r} does not state a frame rate (got {fps!r} fps)")

    def frames() -> Iterator[NDArray[np.uint8]]:
        try:
            yield first
            while True:
                ok, frame = cap.read()
                if not ok:
                    return
                yield frame
        finally:
            cap.release()

    return fps, count, frames()


def derive_coordinates(
    xy: dict[str, NDArray[np.float64]], l20: float | None = None
) -> dict[str, NDArray[np.float64]]:
    """Pendulum coordinates from marker positions (N, 2) in the model frame (Y down).

    ``xy`` holds ``slider`` and ``m1`` and optionally ``m2``. Returns ``X0, l1, phi1`` and, with
    ``m2``, ``L2, phi2`` and (when ``l20`` is given) ``l2 = L2 - l20``. NaN positions give NaN.
    """
    s, r1 = xy["slider"], xy["m1"]
    d1 = r1 - s
    out = {
        "X0": s[:, 0].copy(),
        "l1": np.hypot(d1[:, 0], d1[:, 1]),
        # atan2(dx, dy): angle from the downward vertical, positive towards +X.
        "phi1": np.arctan2(d1[:, 0], d1[:, 1]),
    }
    if "m2" in xy:
        d2 = xy["m2"] - r1
        out["L2"] = np.hypot(d2[:, 0], d2[:, 1])
        out["phi2"] = np.arctan2(d2[:, 0], d2[:, 1])
        if l20 is not None:
            out["l2"] = out["L2"] - l20
    return out


_UNITS = {
    "X0": ("m", "slider (moving pulley O2) position along the slider line"),
    "l1": ("m", "length of the first pendulum, |r1 - r_slider|"),
    "phi1": ("rad", "first pendulum angle from the downward vertical"),
    "L2": ("m", "distance m1 - m2, l20 + l2"),
    "phi2": ("rad", "second pendulum angle from the downward vertical"),
    "l2": ("m", "extension of the m1 - m2 link, L2 - l20"),
}


def track_video(
    video: str | Path,
    markers: MarkerSet | str | Path | None = None,
    calibration: Calibration | str | Path | None = None,
    *,
    l20: float | None = None,
    require_found: bool = True,
    progress: bool = False,
) -> xr.Dataset:
    """Track the markers of ``video`` frame by frame.

    Args:
        video: the video file (anything OpenCV's FFmpeg backend reads).
        markers: a :class:`MarkerSet`, a ``markers.toml`` path, or None for the defaults.
        calibration: a calibration object, a ``calibration.toml`` path, or None (pixels only;
            angles are still derived, lengths are not).
        l20: free length of the m1 - m2 link in m (gives ``l2``); overrides the markers file.
        require_found: raise when a marker is found in no frame at all (a wrong colour).
        progress: show a tqdm progress bar.

    Returns:
        The track as an ``xarray.Dataset`` over ``time`` (s); see the module docstring.

    Raises:
        VisionError: unreadable video, bad markers/calibration file, a marker never found.
    """
    mset = markers if isinstance(markers, MarkerSet) else load_markers(markers)
    mset = mset.with_l20(l20)
    if calibration is None or isinstance(calibration, Calibration):
        calib = calibration
    else:
        calib = load_calibration(calibration)
    fps, count, frames = read_video(video)
    if progress:
        from tqdm import tqdm

        frames = iter(tqdm(frames, total=count or None, unit="frame", desc=Path(video).name))
    names = mset.names
    rows: dict[str, list[tuple[float, float, float, bool]]] = {n: [] for n in names}
    for frame in frames:
        for name, det in detect_frame(frame, mset).items():
            rows[name].append((det.u, det.v, det.area, det.found))
    n = len(rows[names[0]])
    time = np.arange(n) / fps
    found = {k: np.array([r[3] for r in rows[k]], bool) for k in names}
    if require_found:
        for k in names:
            if not found[k].any():
                spec = mset[k]
                raise VisionError(
                    f"marker {k!r} was not found in any of the {n} frames of {str(video)!r} "
                    f"(markers.{k}: hsv_low = {list(spec.hsv_low)}, hsv_high = "
                    f"{list(spec.hsv_high)}, min_area = {spec.min_area} px^2, from "
                    f"{mset.source}); check its colour thresholds"
                )
    uv = {k: np.array([r[:2] for r in rows[k]], float).reshape(n, 2) for k in names}
    data: dict[str, Any] = {}
    for k in names:
        data[f"u_{k}"] = ("time", uv[k][:, 0], {"units": "px", "long_name": f"{k} column"})
        data[f"v_{k}"] = ("time", uv[k][:, 1], {"units": "px", "long_name": f"{k} row"})
        data[f"found_{k}"] = ("time", found[k], {"long_name": f"{k} detected in this frame",
                                                 "units": "1"})
        data[f"area_{k}"] = (
            "time",
            np.array([r[2] for r in rows[k]], float),
            {"units": "px^2", "long_name": f"{k} thresholded blob area"},
        )
    if calib is not None:
        xy = {k: calib.to_model(uv[k]) for k in names}
        for k in names:
            xn, yn = _XY_NAMES[k]
            data[xn] = ("time", xy[k][:, 0], {"units": "m", "long_name": f"{k} X (model frame)"})
            data[yn] = ("time", xy[k][:, 1], {"units": "m", "long_name": f"{k} Y (down)"})
        derived = derive_coordinates(xy, mset.l20)
    else:
        # Pixel axes are parallel to the model axes (perpendicular camera), so angles from
        # pixel differences are the model angles; lengths would be in px and are left out.
        derived = {k: v for k, v in derive_coordinates(uv, None).items() if k in ("phi1", "phi2")}
    for k, v in derived.items():
        units, long_name = _UNITS[k]
        data[k] = ("time", v, {"units": units, "long_name": long_name})
    attrs: dict[str, Any] = {
        "source": "pendulab.vision.track_video",
        "video": str(video),
        "fps": fps,
        "n_frames": n,
        "markers": json.dumps(mset.to_dict()),
        "marker_names": " ".join(names),
        "calibration": json.dumps(calib.to_dict()) if calib is not None else "none",
        "calibration_kind": calib.kind if calib is not None else "none",
        "metres_per_pixel": calib.metres_per_pixel if calib is not None else float("nan"),
        "pendulab_version": _version(),
        "status": "completed",
    }
    if mset.l20 is not None:
        attrs["l20"] = mset.l20
    for k in names:
        attrs[f"n_found_{k}"] = int(found[k].sum())
    ds = xr.Dataset(
        data,
        coords={"time": ("time", time, {"units": "s", "long_name": "frame time, i / fps"})},
        attrs=attrs,
    )
    ds["frame"] = ("time", np.arange(n), {"long_name": "frame index", "units": "1"})
    return ds


def summarize(ds: xr.Dataset) -> str:
    """A human-readable summary: frames, rate, and how often each marker was found."""
    n = int(ds.attrs.get("n_frames", ds.sizes["time"]))
    fps = float(ds.attrs.get("fps", float("nan")))
    lines = [f"{ds.attrs.get('video', '?')}: {n} frames at {fps:.4g} fps ({n / fps:.3f} s)"]
    names = str(ds.attrs.get("marker_names", "")).split()
    for k in names:
        f = np.asarray(ds[f"found_{k}"], bool)
        missing = np.flatnonzero(~f)
        line = f"  {k:6s} found in {int(f.sum())}/{n} frames ({100 * f.mean() if n else 0:.1f}%)"
        if missing.size:
            line += f"; missing in {missing.size}: {_ranges(missing)}"
        lines.append(line)
    return "\n".join(lines)


def _ranges(idx: NDArray[np.int64], limit: int = 8) -> str:
    """Compress sorted frame indices to ``a-b, c, ...`` (first ``limit`` runs)."""
    runs: list[str] = []
    start = prev = int(idx[0])
    for i in [*map(int, idx[1:]), None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        runs.append(f"{start}-{prev}" if prev > start else f"{start}")
        if i is not None:
            start = prev = i
    more = f", ... ({len(runs) - limit} more runs)" if len(runs) > limit else ""
    return ", ".join(runs[:limit]) + more


def write_tracks(ds: xr.Dataset, path: str | Path) -> Path:
    """Write a track as NetCDF (h5netcdf) atomically: a temporary file, then ``os.replace``."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise VisionError(f"output directory {str(parent)!r} does not exist")
    with atomic_path(p) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    return p


def track_main(
    video: str,
    markers: str | None = None,
    calibration: str | None = None,
    output: str = "tracks.nc",
    l20: float | None = None,
    progress: bool = False,
) -> int:
    """``pendulab track`` body: track, write ``output`` and its figure beside it (against
    the video's ground truth where ``VIDEO.truth.csv`` exists), print the summary; returns 0.

    Raises :class:`VisionError` for user errors (the CLI maps it to exit code 2).
    """
    from .track_plot import write_track_figure

    ds = track_video(video, markers, calibration, l20=l20, progress=progress)
    write_tracks(ds, output)
    figure = write_track_figure(ds, output, video)
    print(summarize(ds))
    print(f"wrote: {output}")
    print(f"wrote: {figure}")
    return 0
