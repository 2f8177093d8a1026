"""Synthetic marker videos with known trajectories: ground truth for the tracker.

Markers are drawn as anti-aliased discs at sub-pixel centres (``cv2.circle`` with ``shift`` and
``LINE_AA``) on a grey background, optionally with the cable and link as thin dark lines, and
encoded with H.264 through imageio-ffmpeg. The true centre of each disc is the projection of the
marker's model position through a :class:`~pendulab.vision.calibration.CameraCalibration`, so a
tracked video can be compared with both its true pixels and its true coordinates.

:func:`fig08_motion` is a *kinematic stand-in* for the paper's Fig. 8 scenario (f0 = 0.1 m,
omega = 7 rad/s, l1(0) = 0.49 m, l2(0) = 0.1 m, l20 = 1 m, phi1(0) = pi/6, phi2(0) = -pi/6): smooth
closed-form curves with the scenario's amplitudes and frequencies, not a solution of the
equations of motion. :func:`motion_from_trajectory` takes a real simulated ``Trajectory``
instead.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import cv2
import imageio_ffmpeg
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pendulab.output import atomic_path

from .calibration import CameraCalibration
from .markers import DEFAULT_MARKERS, MarkerSet

__all__ = [
    "NTSC_FPS",
    "SyntheticVideo",
    "default_camera",
    "fig08_motion",
    "make_fig08_video",
    "marker_positions",
    "motion_from_trajectory",
    "render_frames",
    "write_video",
]

#: The paper's camera rate, 59.94 fps, exactly 60000/1001 as NTSC-derived cameras record it.
NTSC_FPS = Fraction(60000, 1001)
_SHIFT = 4  # cv2 fixed-point bits: centres and radii are placed to 1/16 px
_BACKGROUND = (110, 110, 110)  # RGB; neutral grey so blending keeps the markers' hue
_LINK_RGB = (40, 40, 40)


def fig08_motion(t: ArrayLike) -> dict[str, NDArray[np.float64]]:
    """Closed-form Fig. 8-like generalized coordinates at times ``t`` (s).

    Returns ``X0, l1, l2`` (m), ``phi1, phi2`` (rad) and ``l20`` (m, constant), with the
    scenario's initial values and forcing (X0 = f0 sin(omega t), f0 = 0.1 m, omega = 7 rad/s);
    l1 relaxes from 0.49 m towards 0.40 m with a ripple at the forcing frequency, the angles
    oscillate at roughly the pendulum frequencies and decay slowly.
    """
    t = np.asarray(t, dtype=np.float64)
    w = 7.0
    x0 = 0.1 * np.sin(w * t)
    l1 = 0.40 + 0.09 * np.exp(-t / 1.5) + 0.01 * np.sin(w * t)
    w1 = np.sqrt(9.81 / 0.45)  # small-angle pendulum frequency at l1 ~ 0.45 m
    phi1 = (np.pi / 6) * np.exp(-t / 8.0) * np.cos(w1 * t)
    phi2 = -(np.pi / 6) * np.exp(-t / 10.0) * np.cos(0.6 * w1 * t + 0.3 * np.sin(w * t))
    l2 = 0.1 + 0.02 * np.sin(1.3 * w1 * t)
    return {"X0": x0, "l1": l1, "phi1": phi1, "phi2": phi2, "l2": l2, "l20": np.full_like(t, 1.0)}


def motion_from_trajectory(
    trajectory: Any, t: ArrayLike, l20: float | None = None
) -> dict[str, NDArray[np.float64]]:
    """Coordinates of a pendulab ``Trajectory`` (xarray Dataset) linearly interpolated to ``t``.

    Uses ``X0, l1, phi1`` and, when present, ``phi2, l2``; ``l20`` (m) defaults to the dataset's
    ``l20`` attribute, else 0.
    """
    t = np.asarray(t, dtype=np.float64)
    tt = np.asarray(trajectory["time"], dtype=np.float64)
    out = {
        k: np.interp(t, tt, np.asarray(trajectory[k], dtype=np.float64))
        for k in ("X0", "l1", "phi1", "phi2", "l2")
        if k in trajectory
    }
    if l20 is None:
        l20 = float(getattr(trajectory, "attrs", {}).get("l20", 0.0))
    out["l20"] = np.full_like(t, float(l20))
    return out


def marker_positions(
    X0: ArrayLike,
    l1: ArrayLike,
    phi1: ArrayLike,
    phi2: ArrayLike | None = None,
    l2: ArrayLike | None = None,
    l20: ArrayLike = 0.0,
) -> dict[str, NDArray[np.float64]]:
    """Model-frame marker positions (N, 2) in m from generalized coordinates.

    slider = (X0, 0); r1 = slider + l1 (sin phi1, cos phi1); r2 = r1 + (l20 + l2)(sin phi2,
    cos phi2) (Y down). ``m2`` is left out when ``phi2`` is None.
    """
    X0, l1, phi1 = (np.asarray(a, dtype=np.float64) for a in (X0, l1, phi1))
    slider = np.stack([X0, np.zeros_like(X0)], axis=-1)
    r1 = slider + l1[..., None] * np.stack([np.sin(phi1), np.cos(phi1)], axis=-1)
    out = {"slider": slider, "m1": r1}
    if phi2 is not None:
        phi2 = np.asarray(phi2, dtype=np.float64)
        L2 = np.asarray(l20, dtype=np.float64) + (0.0 if l2 is None else np.asarray(l2))
        out["m2"] = r1 + np.asarray(L2)[..., None] * np.stack([np.sin(phi2), np.cos(phi2)], -1)
    return out


def default_camera(width: int = 640, height: int = 480) -> CameraCalibration:
    """A 45-degree-fovy camera 2.2 m from the rig plane framing the Fig. 8 rig (about 260 px/m
    at 640 x 480), with O near the top centre of the image."""
    return CameraCalibration.from_origin_pixel(
        width, height, 45.0, 2.2, ((width - 1) / 2, 0.0625 * height)
    )


def render_frames(
    pixels: Mapping[str, NDArray[np.float64]],
    size: tuple[int, int] = (640, 480),
    markers: MarkerSet = DEFAULT_MARKERS,
    radius_px: float = 6.5,
    hide: Mapping[str, ArrayLike] | None = None,
    links: bool = True,
    background: tuple[int, int, int] = _BACKGROUND,
) -> Iterator[NDArray[np.uint8]]:
    """Yield RGB frames (H x W x 3, uint8) with one disc per marker at ``pixels[name][i]`` (px).

    Args:
        pixels: true centres per marker, (N, 2) arrays in pixel-centre coordinates.
        size: (width, height) in px.
        markers: drawing colours (``MarkerSpec.rgb``).
        radius_px: disc radius in px.
        hide: per marker, the frame indices (or a boolean mask) where a background-grey
            rectangle is drawn over the marker, as an occlusion.
        links: draw the cable (slider - m1) and link (m1 - m2) as 2 px dark lines.
    """
    width, height = size
    n = len(next(iter(pixels.values())))
    hidden = {name: np.zeros(n, bool) for name in pixels}
    for name, frames in (hide or {}).items():
        idx = np.asarray(frames)
        if idx.dtype == bool:
            hidden[name] |= idx
        else:
            hidden[name][idx.astype(int)] = True
    scale = 1 << _SHIFT

    def fx(p: NDArray[np.float64]) -> tuple[int, int]:
        return (round(float(p[0]) * scale), round(float(p[1]) * scale))

    r = round(radius_px * scale)
    half = int(np.ceil(radius_px)) + 3
    for i in range(n):
        img = np.empty((height, width, 3), np.uint8)
        img[:] = background
        if links:
            chain = [pixels[k][i] for k in ("slider", "m1", "m2") if k in pixels]
            for a, b in zip(chain[:-1], chain[1:]):
                cv2.line(img, fx(a), fx(b), _LINK_RGB, 2, cv2.LINE_AA, _SHIFT)
        for spec in markers:
            if spec.name in pixels:
                cv2.circle(img, fx(pixels[spec.name][i]), r, spec.rgb, -1, cv2.LINE_AA, _SHIFT)
        for name, mask in hidden.items():
            if mask[i]:
                u, v = (int(round(c)) for c in pixels[name][i])
                cv2.rectangle(img, (u - half, v - half), (u + half, v + half), background, -1)
        yield img


def write_video(
    path: str | Path,
    frames: Iterable[NDArray[np.uint8]],
    fps: float | Fraction = NTSC_FPS,
    *,
    crf: int = 12,
    pix_fmt: str = "yuv420p",
    preset: str = "veryfast",
) -> Path:
    """Encode RGB frames as H.264 (libx264) with imageio-ffmpeg, atomically.

    ``crf`` is x264's constant rate factor (0 lossless .. 51; 12 is visually lossless here),
    ``pix_fmt`` ``"yuv420p"`` (what cameras and players use) or ``"yuv444p"`` (no chroma
    subsampling). The file appears under ``path`` only once it is complete.
    """
    p = Path(path)
    it = iter(frames)
    first = next(it)
    h, w = first.shape[:2]
    with atomic_path(p, suffix=p.suffix or ".mp4") as tmp:
        gen = imageio_ffmpeg.write_frames(
            str(tmp),
            (w, h),
            fps=fps if isinstance(fps, Fraction) else Fraction(fps).limit_denominator(100000),
            quality=None,
            codec="libx264",
            pix_fmt_out=pix_fmt,
            macro_block_size=1,
            output_params=["-crf", str(int(crf)), "-preset", preset],
        )
        gen.send(None)
        gen.send(np.ascontiguousarray(first))
        for frame in it:
            gen.send(np.ascontiguousarray(frame))
        gen.close()
    return p


@dataclass
class SyntheticVideo:
    """A written synthetic video and its ground truth.

    ``times`` (s), per marker ``pixels`` (N, 2, px) and ``model`` (N, 2, m) positions,
    ``coordinates`` (X0, l1, l2 in m; phi1, phi2 in rad; l20 in m), the camera, and per marker
    the boolean mask of frames where it was hidden.
    """

    path: Path
    fps: float
    times: NDArray[np.float64]
    pixels: dict[str, NDArray[np.float64]]
    model: dict[str, NDArray[np.float64]]
    coordinates: dict[str, NDArray[np.float64]]
    calibration: CameraCalibration
    hidden: dict[str, NDArray[np.bool_]] = field(default_factory=dict)


def make_fig08_video(
    path: str | Path,
    n_frames: int = 180,
    *,
    fps: float | Fraction = NTSC_FPS,
    size: tuple[int, int] = (640, 480),
    camera: CameraCalibration | None = None,
    markers: MarkerSet = DEFAULT_MARKERS,
    marker_radius: float = 0.025,
    hide: Mapping[str, ArrayLike] | None = None,
    crf: int = 12,
    pix_fmt: str = "yuv420p",
    links: bool = True,
    trajectory: Any = None,
    t0: float = 0.0,
) -> SyntheticVideo:
    """Render and encode the Fig. 8 rig's markers (or ``trajectory``'s) for ``n_frames`` frames.

    Args:
        path: output ``.mp4``.
        n_frames: number of frames; frame i is at ``t0 + i / fps`` s.
        camera: defaults to :func:`default_camera` for ``size``.
        marker_radius: marker disc radius in m (drawn at the camera's scale).
        hide: per marker, frames to draw an occluding rectangle over it.
        crf, pix_fmt: encoder settings, see :func:`write_video`.
        trajectory: a pendulab Trajectory to render instead of :func:`fig08_motion`.
    """
    cam = camera if camera is not None else default_camera(*size)
    t = t0 + np.arange(n_frames) / float(fps)
    coords = fig08_motion(t) if trajectory is None else motion_from_trajectory(trajectory, t)
    model = marker_positions(
        coords["X0"],
        coords["l1"],
        coords["phi1"],
        coords.get("phi2"),
        coords.get("l2"),
        coords["l20"],
    )
    model = {k: v for k, v in model.items() if k in markers}
    pixels = {k: cam.project(v) for k, v in model.items()}
    frames = render_frames(
        pixels, size, markers, marker_radius / cam.metres_per_pixel, hide=hide, links=links
    )
    out = write_video(path, frames, fps, crf=crf, pix_fmt=pix_fmt)
    hidden = {k: np.zeros(n_frames, bool) for k in pixels}
    for k, idx in (hide or {}).items():
        a = np.asarray(idx)
        hidden[k] |= a if a.dtype == bool else np.isin(np.arange(n_frames), a)
    return SyntheticVideo(out, float(fps), t, pixels, model, coords, cam, hidden)
