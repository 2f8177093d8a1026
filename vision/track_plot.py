"""The tracking figure of ``pendulab track``: each marker's tracked position over time and,
where the video has a ground truth (``VIDEO.truth.csv``, written by ``pendulab render
--markers``), the truth beside it and the tracking error in its own panel.

Positions are in the model frame (m, Y down) when the track is calibrated, else in pixels
(u right, v down). The truth file's columns: ``time``, and per marker ``u_<name>``,
``v_<name>`` (px) and its model coordinates (``x_slider``/``y_slider``, ``x1``/``y1``,
``x2``/``y2``, m).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MARKER_COLOURS", "figure_path", "read_truth", "track_figure", "tracking_figure",
           "truth_path", "write_track_figure"]

#: the paper's marker colours (green slider, red m1, blue m2)
MARKER_COLOURS = {"slider": "#2ca02c", "m1": "#d62728", "m2": "#1f77b4"}
_XY = {"slider": ("x_slider", "y_slider"), "m1": ("x1", "y1"), "m2": ("x2", "y2")}


def truth_path(video: str | Path) -> Path:
    """Where ``pendulab render --markers`` puts a video's ground truth."""
    return Path(video).with_suffix(".truth.csv")


def read_truth(path: str | Path) -> dict[str, np.ndarray]:
    """The truth CSV's columns by name (``#`` lines are comments)."""
    lines = [ln for ln in Path(path).read_text().splitlines() if ln and not ln.startswith("#")]
    header = lines[0].split(",")
    values = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]], float)
    values = values.reshape(-1, len(header))
    return {name: values[:, j] for j, name in enumerate(header)}


def _series(ds, marker: str, calibrated: bool) -> tuple[tuple[str, str], str]:
    if calibrated:
        return _XY[marker], "m"
    return (f"u_{marker}", f"v_{marker}"), "px"


def track_figure(ds, path: str | Path, truth: dict[str, np.ndarray] | None = None) -> Path:
    """:func:`tracking_figure` saved to ``path`` (.png); returns ``path``."""
    import matplotlib.pyplot as plt

    fig = tracking_figure(ds, truth)
    path = Path(path)
    fig.savefig(path, dpi=130, format="png")
    plt.close(fig)
    return path


def tracking_figure(ds, truth: dict[str, np.ndarray] | None = None):
    """The figure of ``ds`` (a tracks Dataset of :func:`.track.track_video`): one row per
    marker, its two coordinates against time (tracked solid in the marker's colour, truth
    dashed black); with ``truth``, a last row of each marker's tracking error (px, the
    distance between tracked and true pixel centres)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [n for n in str(ds.attrs.get("marker_names", "")).split() if n in _XY]
    calibrated = all(_XY[n][0] in ds for n in names)
    rows = len(names) + (1 if truth is not None else 0)
    fig, axes = plt.subplots(max(rows, 1), 2, figsize=(10, 2.3 * max(rows, 1) + 0.6),
                             sharex=True, squeeze=False, layout="constrained")
    t = np.asarray(ds["time"].values, float)
    for row, marker in enumerate(names):
        (a, b), unit = _series(ds, marker, calibrated)
        for col, var in enumerate((a, b)):
            ax = axes[row, col]
            ax.plot(t, np.asarray(ds[var].values, float), "-", lw=1.0,
                    color=MARKER_COLOURS[marker], label=f"{marker} tracked")
            if truth is not None and var in truth:
                n = min(t.size, truth[var].size)
                ax.plot(truth["time"][:n], truth[var][:n], "--", lw=0.9, color="k",
                        label=f"{marker} truth")
            axis = ("X" if col == 0 else "Y (down)") if unit == "m" else \
                ("u (right)" if col == 0 else "v (down)")
            ax.set_ylabel(f"{marker} {axis} [{unit}]")
            ax.legend(fontsize=7, loc="best")
    if truth is not None:
        for col, ax in enumerate(axes[-1]):
            if col == 1:
                ax.axis("off")
                continue
            for marker in names:
                u, v = f"u_{marker}", f"v_{marker}"
                if u not in truth:
                    continue
                n = min(t.size, truth[u].size)
                err = np.hypot(np.asarray(ds[u].values[:n], float) - truth[u][:n],
                               np.asarray(ds[v].values[:n], float) - truth[v][:n])
                ax.plot(t[:n], err, lw=0.9, color=MARKER_COLOURS[marker],
                        label=f"{marker}: RMS {np.sqrt(np.nanmean(err ** 2)):.2f} px")
            ax.set_ylabel("tracking error [px]")
            ax.legend(fontsize=7, loc="best")
    for col in range(2):  # the lowest visible panel of each column carries the time axis
        shown = [ax for ax in axes[:, col] if ax.axison]
        if shown:
            shown[-1].set_xlabel("time [s]")
            shown[-1].xaxis.set_tick_params(labelbottom=True)
    what = "against the render's ground truth" if truth is not None else "(no ground truth)"
    fig.suptitle(f"{Path(str(ds.attrs.get('video', '?'))).name}: tracked markers {what}",
                 fontsize=10)
    return fig


def figure_path(output: str | Path) -> Path:
    """The figure beside a tracks file: ``tracks.nc`` -> ``tracks.png``."""
    return Path(output).with_suffix(".png")


def write_track_figure(ds: Any, output: str | Path, video: str | Path) -> Path:
    """:func:`track_figure` of ``ds`` beside ``output``, against the video's truth file when
    there is one; written atomically."""
    from pendulab.output import atomic_path

    truth_file = truth_path(video)
    truth = read_truth(truth_file) if truth_file.exists() else None
    target = figure_path(output)
    with atomic_path(target, suffix=".png") as tmp:
        track_figure(ds, tmp, truth)
    return target
