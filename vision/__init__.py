"""Marker tracking from video: the paper's vision-based measurement (Sect. 4.3)."""

from .calibration import (
    Calibration,
    CameraCalibration,
    TwoPointCalibration,
    load_calibration,
    write_calibration,
)
from .detect import Detection, detect_frame
from .markers import DEFAULT_MARKERS, MarkerSet, MarkerSpec, VisionError, load_markers
from .track import derive_coordinates, read_video, summarize, track_main, track_video, write_tracks

__all__ = [
    "DEFAULT_MARKERS",
    "Calibration",
    "CameraCalibration",
    "Detection",
    "MarkerSet",
    "MarkerSpec",
    "TwoPointCalibration",
    "VisionError",
    "derive_coordinates",
    "detect_frame",
    "load_calibration",
    "load_markers",
    "read_video",
    "summarize",
    "track_main",
    "track_video",
    "write_calibration",
    "write_tracks",
]
