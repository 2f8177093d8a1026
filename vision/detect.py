"""Per-frame colour detection of markers and their sub-pixel centres.

Pixel convention (the same as OpenCV's drawing and moments): pixel ``(u, v)`` with integer
coordinates is the *centre* of column ``u``, row ``v``; ``u`` grows to the right, ``v`` down.

Detection of one marker in one BGR frame:

1. threshold the frame's HSV image with the marker's box (two boxes for a wrapping red hue);
2. keep the largest 8-connected blob whose area is within ``[min_area, max_area]`` (px^2);
3. centre: ``"mask"`` takes the moments of that blob's binary mask; ``"weighted"`` (default)
   takes intensity moments over the blob dilated by two pixels, each pixel weighted by its chroma
   ``max(R, G, B) - min(R, G, B)`` above the local background's (a ring around the blob), and only
   pixels of the marker's hue (+-10 OpenCV units) count. An anti-aliased edge pixel over a grey
   background or a dark cable is ``a*C + (1 - a)*G``, whose chroma is ``a*chroma(C)``: linear in
   the covered fraction ``a``, which makes the centroid sub-pixel rather than quantised to the
   threshold's staircase (and, with 4:2:0 video, to the 2 x 2 chroma blocks).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from .markers import MarkerSet, MarkerSpec

__all__ = ["Detection", "detect_frame", "detect_marker", "marker_mask"]

_NOT_FOUND_AREA = 0.0
# Support dilation (px) around the thresholded blob: covers the anti-aliased rim, which the HSV
# threshold cuts off because rim pixels are desaturated by the blend with the background.
_RIM = 2
# Further ring (px) outside the support from which the local background colour is taken.
_RING = 3
_K3 = np.ones((3, 3), np.uint8)
# Hue tolerance (OpenCV hue units, 2 degrees each) added to the marker's range for rim pixels,
# whose hue is noisier than the core's because they carry little colour.
_HUE_SLACK = 10


@dataclass(frozen=True)
class Detection:
    """One marker in one frame: centre in px (NaN when not found), blob area in px^2."""

    u: float
    v: float
    area: float
    found: bool

    @staticmethod
    def missing() -> Detection:
        return Detection(float("nan"), float("nan"), _NOT_FOUND_AREA, False)


def marker_mask(hsv: NDArray[np.uint8], spec: MarkerSpec) -> NDArray[np.uint8]:
    """Binary mask (0/255) of the pixels inside the marker's HSV box, hue wrap included."""
    lo = np.array(spec.hsv_low, np.uint8)
    hi = np.array(spec.hsv_high, np.uint8)
    if not spec.hue_wraps:
        return cv2.inRange(hsv, lo, hi)
    # Red straddles hue 0: [lo_h, 179] OR [0, hi_h] with the same S and V bounds.
    a = cv2.inRange(hsv, lo, np.array([179, hi[1], hi[2]], np.uint8))
    b = cv2.inRange(hsv, np.array([0, lo[1], lo[2]], np.uint8), hi)
    return cv2.bitwise_or(a, b)


def _hue_gate(hsv_roi: NDArray[np.uint8], spec: MarkerSpec) -> NDArray[np.bool_]:
    """Pixels whose hue is within the marker's hue range widened by ``_HUE_SLACK``.

    Blending a colour with a grey background changes saturation and value but not hue, so the
    desaturated rim keeps the marker's hue while a neighbouring marker of another colour does not.
    """
    h = hsv_roi[:, :, 0].astype(np.int16)
    lo, hi = spec.hsv_low[0] - _HUE_SLACK, spec.hsv_high[0] + _HUE_SLACK
    if spec.hue_wraps:
        return (h >= lo) | (h <= hi)
    return ((h >= lo) & (h <= hi)) | (h >= lo + 180) | (h <= hi - 180)


def _weighted_centre(
    frame: NDArray[np.uint8],
    hsv: NDArray[np.uint8],
    spec: MarkerSpec,
    blob: NDArray[np.uint8],
    x0: int,
    y0: int,
) -> tuple[float, float] | None:
    """Chroma-weighted centroid of ``blob`` (ROI mask) within ``frame`` at (x0, y0)."""
    support = cv2.dilate(blob, _K3, iterations=_RIM)
    outer = cv2.dilate(support, _K3, iterations=_RING)
    ring = (outer > 0) & (support == 0)
    h, w = blob.shape
    if ring.sum() < 4:  # blob touches the image edge everywhere: no background to compare with
        return None
    roi = frame[y0 : y0 + h, x0 : x0 + w]
    # Chroma (max - min over B, G, R) of a*C + (1 - a)*G is a*chroma(C) for ANY grey G, so the
    # weight stays linear in coverage where the disc meets the background and a dark cable
    # alike (a colour distance to the background over-weights the pixels over the cable).
    chroma = roi.max(axis=2).astype(np.float32) - roi.min(axis=2).astype(np.float32)
    # Ring pixels give the background's chroma plus its noise (compression, sensor); weights
    # below that are noise that would pull the centroid towards the ROI centre: removed.
    floor = float(np.percentile(chroma[ring], 90))
    dist = chroma - floor
    keep = (support > 0) & _hue_gate(hsv[y0 : y0 + h, x0 : x0 + w], spec)
    weight = np.where(keep, np.clip(dist, 0.0, None), 0.0).astype(np.float32)
    m = cv2.moments(weight, binaryImage=False)
    if m["m00"] <= 0:
        return None
    return x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"]


def detect_marker(frame: NDArray[np.uint8], hsv: NDArray[np.uint8], spec: MarkerSpec) -> Detection:
    """Find ``spec`` in a BGR ``frame`` (with its HSV image ``hsv``); never raises on absence."""
    full = marker_mask(hsv, spec)
    # Label only the bounding box of the thresholded pixels: usually a few marker-sized blobs,
    # so this is ~10x cheaper than labelling the whole frame, with identical results.
    bx, by, bw_, bh_ = cv2.boundingRect(full)
    if bw_ == 0 or bh_ == 0:
        return Detection.missing()
    mask = full[by : by + bh_, bx : bx + bw_]
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return Detection.missing()
    areas = stats[1:, cv2.CC_STAT_AREA].astype(float)
    ok = (areas >= spec.min_area) & (areas <= spec.max_area)
    if not ok.any():
        return Detection.missing()
    # Largest acceptable blob: specks of the same hue elsewhere (reflections) are smaller.
    label = 1 + int(np.argmax(np.where(ok, areas, -1.0)))
    area = float(areas[label - 1])
    pad = _RIM + _RING + 1
    lx, ly, bw, bh = (int(s) for s in stats[label, :4])  # in the labelled box
    x, y = lx + bx, ly + by  # in the frame
    H, W = full.shape
    if x <= 0 or y <= 0 or x + bw >= W or y + bh >= H:
        # cut by the image border: its centre would be biased towards the inside, so the
        # marker counts as not found (NaN + flag) rather than as a wrong position
        return Detection.missing()
    x0, y0 = max(x - pad, 0), max(y - pad, 0)
    x1, y1 = min(x + bw + pad, W), min(y + bh + pad, H)
    # The blob inside a padded ROI: the padding holds the anti-aliased rim and background ring.
    blob = np.zeros((y1 - y0, x1 - x0), np.uint8)
    blob[y - y0 : y - y0 + bh, x - x0 : x - x0 + bw] = labels[ly : ly + bh, lx : lx + bw] == label
    centre = None
    if spec.centre == "weighted":
        centre = _weighted_centre(frame, hsv, spec, blob, x0, y0)
    if centre is None:
        m = cv2.moments(blob, binaryImage=True)
        centre = (x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"])
    return Detection(float(centre[0]), float(centre[1]), area, True)


def detect_frame(frame: NDArray[np.uint8], markers: MarkerSet) -> dict[str, Detection]:
    """Detect every marker of ``markers`` in one BGR frame (uint8, H x W x 3)."""
    hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
    return {spec.name: detect_marker(frame, hsv, spec) for spec in markers}
