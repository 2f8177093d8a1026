"""Marker specifications: which colour each tracked body carries, and how to find it.

The rig carries up to three coloured markers (the paper, Sect. 4.3 and Fig. 2: a green marker on
the slider, other colours on the pendulum bodies):

- ``slider``: the moving pulley O2, whose horizontal position is the excitation X0;
- ``m1``: the first pendulum body;
- ``m2``: the second pendulum body (optional; without it phi2 and l2 are not derived).

A ``markers.toml`` file overrides the defaults::

    l20 = 1.0                       # optional: free length of the m1-m2 link, m (gives l2)

    [markers.slider]
    hsv_low = [45, 120, 60]         # OpenCV HSV: H in 0..179, S and V in 0..255
    hsv_high = [75, 255, 255]
    rgb = [0, 200, 0]               # optional: drawing colour for synthetic videos
    min_area = 6                    # optional: smallest accepted blob, px^2
    max_area = 5000                 # optional: largest accepted blob, px^2
    centre = "weighted"             # optional: "weighted" (sub-pixel, default) | "mask"

    [markers.m1]                    # a hue range with hsv_low[0] > hsv_high[0] wraps through 0
    hsv_low = [170, 120, 60]        # (red: 170..179 and 0..10)
    hsv_high = [10, 255, 255]

Only the markers listed in the file are tracked; ``slider`` and ``m1`` are required, ``m2`` is
optional. Unknown keys are errors, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pendulab.errors import UserError

__all__ = [
    "MARKER_NAMES",
    "DEFAULT_MARKERS",
    "MarkerSet",
    "MarkerSpec",
    "VisionError",
    "load_markers",
]

#: Marker roles in the order they are reported; ``m2`` is the only optional one.
MARKER_NAMES: tuple[str, ...] = ("slider", "m1", "m2")
_REQUIRED = ("slider", "m1")
_CENTRE_METHODS = ("weighted", "mask")


class VisionError(UserError):
    """A user error in vision input (video, markers, calibration): one clear message.

    The command line maps it to exit code 2.
    """


def _triple(value: Any, where: str, upper: tuple[int, int, int]) -> tuple[int, int, int]:
    """Validate an integer triple within ``0..upper[i]`` (HSV or RGB)."""
    if (
        not isinstance(value, list | tuple)
        or len(value) != 3
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise VisionError(f"{where} must be a list of three integers, got {value!r}")
    for v, hi in zip(value, upper):
        if not 0 <= v <= hi:
            raise VisionError(f"{where} = {list(value)!r}: each entry must lie in 0..{hi}")
    return (int(value[0]), int(value[1]), int(value[2]))


_HSV_MAX = (179, 255, 255)  # OpenCV's 8-bit HSV: hue is degrees / 2
_RGB_MAX = (255, 255, 255)


@dataclass(frozen=True)
class MarkerSpec:
    """One coloured marker and the HSV box that selects it.

    Attributes:
        name: role, one of ``MARKER_NAMES``.
        hsv_low, hsv_high: inclusive OpenCV HSV bounds (H 0..179, S and V 0..255). If
            ``hsv_low[0] > hsv_high[0]`` the hue range wraps through 0 (red markers).
        rgb: drawing colour (0..255) used by :mod:`pendulab.vision.synthetic`.
        min_area, max_area: accepted blob area in px^2 (thresholded pixels); smaller blobs are
            noise, larger ones are something else of the same colour.
        centre: ``"weighted"`` (colour-contrast-weighted moments, sub-pixel, default) or
            ``"mask"`` (moments of the binary mask, coarser but background-independent).
    """

    name: str
    hsv_low: tuple[int, int, int]
    hsv_high: tuple[int, int, int]
    rgb: tuple[int, int, int] = (255, 255, 255)
    min_area: float = 6.0
    max_area: float = math.inf
    centre: str = "weighted"

    def __post_init__(self) -> None:
        if self.name not in MARKER_NAMES:
            raise VisionError(f"unknown marker {self.name!r}: expected one of {MARKER_NAMES}")
        _triple(self.hsv_low, f"markers.{self.name}.hsv_low", _HSV_MAX)
        _triple(self.hsv_high, f"markers.{self.name}.hsv_high", _HSV_MAX)
        _triple(self.rgb, f"markers.{self.name}.rgb", _RGB_MAX)
        for i, ch in ((1, "S"), (2, "V")):
            if self.hsv_low[i] > self.hsv_high[i]:
                raise VisionError(
                    f"markers.{self.name}: {ch} range is empty "
                    f"(hsv_low[{i}] = {self.hsv_low[i]} > hsv_high[{i}] = {self.hsv_high[i]}); "
                    "only the hue may wrap"
                )
        if not (self.min_area > 0 and self.max_area >= self.min_area):
            raise VisionError(
                f"markers.{self.name}: need 0 < min_area <= max_area, "
                f"got min_area = {self.min_area}, max_area = {self.max_area}"
            )
        if self.centre not in _CENTRE_METHODS:
            raise VisionError(
                f"markers.{self.name}.centre = {self.centre!r}: expected one of {_CENTRE_METHODS}"
            )

    @property
    def hue_wraps(self) -> bool:
        """True when the hue range passes through 0 (e.g. red: 170..179 and 0..10)."""
        return self.hsv_low[0] > self.hsv_high[0]

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (TOML/JSON friendly; an infinite max_area is left out)."""
        d: dict[str, Any] = {
            "hsv_low": list(self.hsv_low),
            "hsv_high": list(self.hsv_high),
            "rgb": list(self.rgb),
            "min_area": self.min_area,
            "centre": self.centre,
        }
        if math.isfinite(self.max_area):
            d["max_area"] = self.max_area
        return d


@dataclass(frozen=True)
class MarkerSet:
    """The markers to track, keyed by role, plus the link's free length ``l20`` (m) if known."""

    markers: Mapping[str, MarkerSpec]
    l20: float | None = None
    source: str = "defaults"
    _order: tuple[str, ...] = field(init=False, repr=False, default=())

    def __post_init__(self) -> None:
        for req in _REQUIRED:
            if req not in self.markers:
                raise VisionError(
                    f"{self.source}: marker {req!r} is required (markers.{req} is missing)"
                )
        for key, spec in self.markers.items():
            if key != spec.name:
                raise VisionError(f"{self.source}: marker key {key!r} != spec name {spec.name!r}")
        if self.l20 is not None and not (math.isfinite(self.l20) and self.l20 >= 0):
            raise VisionError(f"{self.source}: l20 = {self.l20!r} must be a length >= 0 in m")
        # Report in the fixed role order whatever order the file used.
        object.__setattr__(self, "_order", tuple(n for n in MARKER_NAMES if n in self.markers))

    def __iter__(self) -> Iterator[MarkerSpec]:
        return (self.markers[n] for n in self._order)

    def __len__(self) -> int:
        return len(self._order)

    def __contains__(self, name: object) -> bool:
        return name in self.markers

    def __getitem__(self, name: str) -> MarkerSpec:
        return self.markers[name]

    @property
    def names(self) -> tuple[str, ...]:
        return self._order

    def with_l20(self, l20: float | None) -> MarkerSet:
        """A copy with ``l20`` (m) replaced; ``None`` keeps the current value."""
        if l20 is None:
            return self
        return MarkerSet(dict(self.markers), l20=float(l20), source=self.source)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"markers": {s.name: s.to_dict() for s in self}}
        if self.l20 is not None:
            d["l20"] = self.l20
        return d


#: Defaults: green slider (as in the paper's Fig. 2), red m1, blue m2, chosen so the three hues
#: are 120 degrees apart and survive 4:2:0 chroma subsampling of the video without overlap.
DEFAULT_MARKERS = MarkerSet(
    {
        "slider": MarkerSpec("slider", (45, 120, 60), (75, 255, 255), rgb=(0, 200, 0)),
        "m1": MarkerSpec("m1", (170, 120, 60), (10, 255, 255), rgb=(220, 30, 30)),
        "m2": MarkerSpec("m2", (105, 120, 60), (130, 255, 255), rgb=(30, 60, 230)),
    }
)

_SPEC_KEYS = {"hsv_low", "hsv_high", "rgb", "min_area", "max_area", "centre"}


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise VisionError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def load_markers(path: str | Path | None = None, *, l20: float | None = None) -> MarkerSet:
    """Load a ``markers.toml`` (format in the module docstring); ``None`` gives the defaults.

    Args:
        path: the TOML file, or None for :data:`DEFAULT_MARKERS`.
        l20: free length of the m1-m2 link in m; overrides the file's ``l20`` when given.

    Raises:
        VisionError: missing/unreadable file, TOML syntax error, unknown or malformed keys.
    """
    if path is None:
        return DEFAULT_MARKERS.with_l20(l20)
    p = Path(path)
    if not p.is_file():
        raise VisionError(f"markers file {str(p)!r} does not exist")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise VisionError(f"markers file {str(p)!r} cannot be read: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise VisionError(f"markers file {str(p)!r} is not valid TOML: {exc}") from exc
    unknown = set(data) - {"markers", "l20"}
    if unknown:
        raise VisionError(f"{p}: unknown top-level key(s) {sorted(unknown)}; expected markers, l20")
    table = data.get("markers")
    if not isinstance(table, dict) or not table:
        raise VisionError(f"{p}: needs a [markers.<name>] table for each of {_REQUIRED}")
    specs: dict[str, MarkerSpec] = {}
    for name, entry in table.items():
        where = f"{p}: markers.{name}"
        if name not in MARKER_NAMES:
            raise VisionError(f"{where}: unknown marker, expected one of {MARKER_NAMES}")
        if not isinstance(entry, dict):
            raise VisionError(f"{where} must be a table")
        bad = set(entry) - _SPEC_KEYS
        if bad:
            raise VisionError(
                f"{where}: unknown key(s) {sorted(bad)}; allowed {sorted(_SPEC_KEYS)}"
            )
        for req in ("hsv_low", "hsv_high"):
            if req not in entry:
                raise VisionError(f"{where}.{req} is missing")
        default_rgb = DEFAULT_MARKERS[name].rgb if name in DEFAULT_MARKERS else (255, 255, 255)
        kwargs: dict[str, Any] = {
            "hsv_low": _triple(entry["hsv_low"], f"{where}.hsv_low", _HSV_MAX),
            "hsv_high": _triple(entry["hsv_high"], f"{where}.hsv_high", _HSV_MAX),
            "rgb": _triple(entry.get("rgb", list(default_rgb)), f"{where}.rgb", _RGB_MAX),
        }
        for key in ("min_area", "max_area"):
            if key in entry:
                kwargs[key] = _number(entry[key], f"{where}.{key}")
        if "centre" in entry:
            kwargs["centre"] = entry["centre"]
        try:
            specs[name] = MarkerSpec(name, **kwargs)
        except VisionError as exc:
            raise VisionError(f"{p}: {exc}") from None
    file_l20 = _number(data["l20"], f"{p}: l20") if "l20" in data else None
    return MarkerSet(specs, l20=file_l20, source=str(p)).with_l20(l20)
