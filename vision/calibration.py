"""Pixel <-> model-metre calibrations.

Model frame (``docs/physics.md``, "Coordinates and geometry"): origin O on the slider line, X to
the right, Y *down* (gravity +Y), metres. Pixel frame: ``u`` right, ``v`` down, integer values
at pixel centres (OpenCV's convention). Both calibrations assume a camera looking perpendicular
at the rig plane with its image rows parallel to the slider line, so the image's v-down already
matches the model's Y-down and the map is a uniform scale plus an offset; what differs is how
the scale is known.

``calibration.toml``, exactly one of the two tables::

    # A real stand: two reference points a known distance apart, and where O is.
    [two_point]
    p1 = [102.0, 240.5]       # px, a reference mark
    p2 = [538.0, 240.5]       # px, another reference mark
    distance = 0.5            # m between p1 and p2
    origin = [320.0, 60.0]    # px where the model origin O appears

    # A rendered scene (e.g. MuJoCo): a pinhole camera at distance D from the rig plane.
    [camera]
    width = 640               # px
    height = 480              # px
    fovy_deg = 45.0           # vertical field of view, degrees (MuJoCo's camera "fovy")
    distance = 2.2            # m, optical centre to the rig plane along the optical axis
    origin = [320.0, 60.0]    # px where O appears ...
    # look_at = [0.0, 0.7]    # ... or: model point (X, Y) in m on the optical axis (one of them)

For the camera the principal point is the image centre, ``((W - 1)/2, (H - 1)/2)`` in pixel-centre
coordinates (MuJoCo renders a symmetric frustum), and the focal length in px is
``f = (H / 2) / tan(fovy / 2)`` (square pixels). A model point at height ``z`` (m, towards the
camera) off the rig plane projects as ``u = cx + f (X - Xc) / (D - z)``, ``v = cy + f (Y - Yc) / (D
- z)`` with ``(Xc, Yc)`` the model point on the optical axis; in the plane (``z = 0``) this is
the scale ``f / D`` px/m.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pendulab.output import write_text_atomic

from .markers import VisionError

__all__ = [
    "Calibration",
    "CameraCalibration",
    "TwoPointCalibration",
    "load_calibration",
    "write_calibration",
]


@runtime_checkable
class Calibration(Protocol):
    """What the tracker needs from a calibration."""

    kind: str

    def to_model(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """(..., 2) pixel coordinates (u, v) -> (..., 2) model coordinates (X, Y) in m."""
        ...

    def to_pixels(self, points: ArrayLike) -> NDArray[np.float64]:
        """(..., 2) model coordinates (X, Y) in m -> (..., 2) pixel coordinates (u, v)."""
        ...

    @property
    def metres_per_pixel(self) -> float:
        """Scale in the rig plane, m/px."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """The TOML table form, ``{"two_point": {...}}`` or ``{"camera": {...}}``."""
        ...


def _pair(value: Any, where: str) -> tuple[float, float]:
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(v) for v in value)
    ):
        raise VisionError(f"{where} must be a pair of finite numbers [u, v], got {value!r}")
    return (float(value[0]), float(value[1]))


def _positive(value: Any, where: str, unit: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value <= 0
    ):
        raise VisionError(f"{where} = {value!r} must be a positive number ({unit})")
    return float(value)


def _as_xy(a: ArrayLike, what: str) -> NDArray[np.float64]:
    arr = np.asarray(a, dtype=np.float64)
    if arr.shape[-1:] != (2,):
        raise ValueError(f"{what} must have shape (..., 2), got {arr.shape}")
    return arr


@dataclass(frozen=True)
class TwoPointCalibration:
    """Scale from two image points ``p1``, ``p2`` (px) a known ``distance`` (m) apart.

    ``origin`` is the pixel of the model origin O. X = (u - u_O) * s, Y = (v - v_O) * s with
    s = distance / |p2 - p1| in m/px.
    """

    p1: tuple[float, float]
    p2: tuple[float, float]
    distance: float
    origin: tuple[float, float]
    kind: str = "two_point"

    def __post_init__(self) -> None:
        sep = math.dist(self.p1, self.p2)
        # Points closer than a pixel give a scale dominated by the click/detection error.
        if not sep >= 1.0:
            raise VisionError(
                f"two_point calibration: p1 = {list(self.p1)} and p2 = {list(self.p2)} "
                f"coincide (|p2 - p1| = {sep:.3g} px, need >= 1 px)"
            )
        _positive(self.distance, "two_point.distance", "m")

    @property
    def metres_per_pixel(self) -> float:
        return self.distance / math.dist(self.p1, self.p2)

    def to_model(self, pixels: ArrayLike) -> NDArray[np.float64]:
        uv = _as_xy(pixels, "pixels")
        return (uv - np.asarray(self.origin)) * self.metres_per_pixel

    def to_pixels(self, points: ArrayLike) -> NDArray[np.float64]:
        xy = _as_xy(points, "points")
        return xy / self.metres_per_pixel + np.asarray(self.origin)

    def to_dict(self) -> dict[str, Any]:
        return {
            "two_point": {
                "p1": list(self.p1),
                "p2": list(self.p2),
                "distance": self.distance,
                "origin": list(self.origin),
            }
        }


@dataclass(frozen=True)
class CameraCalibration:
    """A pinhole camera looking perpendicular at the rig plane (a rendered scene).

    Attributes:
        width, height: image size in px.
        fovy_deg: vertical field of view in degrees.
        distance: optical centre to the rig plane along the optical axis, m.
        look_at: model point (X, Y) in m on the optical axis. :meth:`from_origin_pixel` builds it
            from the pixel at which the model origin appears instead.
    """

    width: int
    height: int
    fovy_deg: float
    distance: float
    look_at: tuple[float, float]
    kind: str = "camera"

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise VisionError(f"camera.{name} = {v!r} must be a positive integer (px)")
        if not (isinstance(self.fovy_deg, int | float) and 0 < self.fovy_deg < 180):
            raise VisionError(f"camera.fovy_deg = {self.fovy_deg!r} must lie in (0, 180) degrees")
        _positive(self.distance, "camera.distance", "m")
        _pair(self.look_at, "camera.look_at")

    @classmethod
    def from_origin_pixel(
        cls,
        width: int,
        height: int,
        fovy_deg: float,
        distance: float,
        origin: tuple[float, float],
    ) -> CameraCalibration:
        """The camera for which the model origin O appears at pixel ``origin``."""
        tmp = cls(width, height, fovy_deg, distance, (0.0, 0.0))
        # With look_at = 0 the origin is at the principal point; shifting the axis by -d moves
        # O's image by +d * f / D, so solve for the axis point that puts O at ``origin``.
        o = tmp.unproject(np.asarray(origin, dtype=float))
        return cls(width, height, fovy_deg, distance, (-float(o[0]), -float(o[1])))

    @property
    def focal_px(self) -> float:
        """Focal length in px, ``(H / 2) / tan(fovy / 2)``."""
        return 0.5 * self.height / math.tan(math.radians(self.fovy_deg) / 2)

    @property
    def principal_point(self) -> tuple[float, float]:
        """Image centre in pixel-centre coordinates, px."""
        return ((self.width - 1) / 2, (self.height - 1) / 2)

    @property
    def metres_per_pixel(self) -> float:
        return self.distance / self.focal_px

    @property
    def origin_pixel(self) -> tuple[float, float]:
        o = self.project(np.zeros(2))
        return (float(o[0]), float(o[1]))

    def project(self, points_model: ArrayLike) -> NDArray[np.float64]:
        """Model points (..., 2) [X, Y] in the plane or (..., 3) [X, Y, z] -> pixels (..., 2).

        ``z`` is the height off the rig plane towards the camera, m.
        """
        p = np.asarray(points_model, dtype=np.float64)
        if p.shape[-1] not in (2, 3):
            raise ValueError(f"points_model must have shape (..., 2) or (..., 3), got {p.shape}")
        z = p[..., 2] if p.shape[-1] == 3 else np.zeros(p.shape[:-1])
        depth = self.distance - z
        if np.any(depth <= 0):
            raise ValueError("a point lies at or behind the camera's optical centre")
        scale = (self.focal_px / depth)[..., None]
        return np.asarray(self.principal_point) + (p[..., :2] - np.asarray(self.look_at)) * scale

    def unproject(self, pixels: ArrayLike, z: float | ArrayLike = 0.0) -> NDArray[np.float64]:
        """Pixels (..., 2) -> model points (..., 2) [X, Y] in m at height ``z`` off the plane."""
        uv = _as_xy(pixels, "pixels")
        depth = (self.distance - np.asarray(z, dtype=np.float64))[..., None]
        return np.asarray(self.look_at) + (uv - np.asarray(self.principal_point)) * depth / (
            self.focal_px
        )

    def to_model(self, pixels: ArrayLike) -> NDArray[np.float64]:
        return self.unproject(pixels)

    def to_pixels(self, points: ArrayLike) -> NDArray[np.float64]:
        return self.project(_as_xy(points, "points"))

    def to_dict(self) -> dict[str, Any]:
        return {
            "camera": {
                "width": self.width,
                "height": self.height,
                "fovy_deg": self.fovy_deg,
                "distance": self.distance,
                "look_at": list(self.look_at),
            }
        }


_TWO_POINT_KEYS = {"p1", "p2", "distance", "origin"}
_CAMERA_KEYS = {"width", "height", "fovy_deg", "distance", "origin", "look_at"}


def calibration_from_dict(data: dict[str, Any], source: str = "calibration") -> Calibration:
    """Build a calibration from its TOML table form (see the module docstring)."""
    tables = set(data)
    if tables not in ({"two_point"}, {"camera"}):
        raise VisionError(
            f"{source}: needs exactly one table, [two_point] or [camera]; found {sorted(tables)}"
        )
    if "two_point" in data:
        t = data["two_point"]
        if not isinstance(t, dict):
            raise VisionError(f"{source}: two_point must be a table")
        missing, extra = _TWO_POINT_KEYS - set(t), set(t) - _TWO_POINT_KEYS
        if missing or extra:
            raise VisionError(
                f"{source}: [two_point] needs keys {sorted(_TWO_POINT_KEYS)}"
                + (f"; missing {sorted(missing)}" if missing else "")
                + (f"; unknown {sorted(extra)}" if extra else "")
            )
        try:
            return TwoPointCalibration(
                _pair(t["p1"], "two_point.p1"),
                _pair(t["p2"], "two_point.p2"),
                _positive(t["distance"], "two_point.distance", "m"),
                _pair(t["origin"], "two_point.origin"),
            )
        except VisionError as exc:
            raise VisionError(f"{source}: {exc}") from None
    t = data["camera"]
    if not isinstance(t, dict):
        raise VisionError(f"{source}: camera must be a table")
    extra = set(t) - _CAMERA_KEYS
    missing = {"width", "height", "fovy_deg", "distance"} - set(t)
    if extra or missing:
        raise VisionError(
            f"{source}: [camera] keys are {sorted(_CAMERA_KEYS)}"
            + (f"; missing {sorted(missing)}" if missing else "")
            + (f"; unknown {sorted(extra)}" if extra else "")
        )
    if ("origin" in t) == ("look_at" in t):
        raise VisionError(f"{source}: [camera] needs exactly one of origin (px) or look_at (m)")
    try:
        fovy = t["fovy_deg"]
        if isinstance(fovy, bool) or not isinstance(fovy, int | float):
            raise VisionError(f"camera.fovy_deg = {fovy!r} must be a number (degrees)")
        dist = _positive(t["distance"], "camera.distance", "m")
        args = (t["width"], t["height"], float(fovy), dist)
        if "origin" in t:
            return CameraCalibration.from_origin_pixel(*args, _pair(t["origin"], "camera.origin"))
        return CameraCalibration(*args, _pair(t["look_at"], "camera.look_at"))
    except VisionError as exc:
        raise VisionError(f"{source}: {exc}") from None


def load_calibration(path: str | Path) -> Calibration:
    """Read a ``calibration.toml``; every problem is a :class:`VisionError` naming the file."""
    p = Path(path)
    if not p.is_file():
        raise VisionError(f"calibration file {str(p)!r} does not exist")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise VisionError(f"calibration file {str(p)!r} cannot be read: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise VisionError(f"calibration file {str(p)!r} is not valid TOML: {exc}") from exc
    return calibration_from_dict(data, str(p))


def _toml_value(v: Any) -> str:
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    return json.dumps(v)


def write_calibration(calibration: Calibration, path: str | Path) -> Path:
    """Write ``calibration`` as TOML (atomically: a temporary file, then ``os.replace``)."""
    p = Path(path)
    lines = []
    for table, values in calibration.to_dict().items():
        lines.append(f"[{table}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in values.items())
    return write_text_atomic(p, "\n".join(lines) + "\n")
