"""The figures for papers, checked by structure (panels, axis labels with units, legend names,
marker sizes, y ranges), not by pixels: the orbit diagram (2 million points, passes named,
the exponents in their own panel), the Poincare figure, the Lyapunov figure and the tracking
figure of ``pendulab track``."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

from pendulab.analysis.plots import (  # noqa: E402
    chain_labels,
    converged_range,
    lyapunov_figure,
    orbit_diagram_figure,
    poincare_figure,
    point_style,
)
from pendulab.netcdf_meta import parameter_attrs  # noqa: E402
from pendulab.vision.track_plot import tracking_figure  # noqa: E402

OMEGA = "excitation.omega"


def diagram(n_values: int, samples: int, lyapunov: bool) -> xr.Dataset:
    """An orbit diagram as ``pendulab sweep`` writes it: an up and a down pass."""
    rng = np.random.default_rng(0)
    up = np.linspace(7.9, 9.0, n_values)
    x = np.concatenate([up, up[::-1]])
    chain = np.repeat([0, 1], n_values)
    step = np.concatenate([np.arange(n_values)] * 2)
    l1 = 0.8 + 0.1 * np.sin(3 * x)[:, None] + 0.02 * rng.standard_normal((x.size, samples))
    data = {"l1": (("point", "sample"), l1), "gap": ("point", np.zeros(x.size, bool))}
    if lyapunov:
        lam = 0.05 * np.sin(5 * x)[:, None] * np.ones((1, 2))
        data.update(lyapunov=(("point", "exponent"), lam),
                    lyapunov_error=(("point", "exponent"), 0.01 * np.ones_like(lam)),
                    lyapunov_flagged=(("point", "exponent"), (np.arange(x.size) % 7 == 0)[
                        :, None] * np.ones((1, 2), bool)))
    return xr.Dataset(data, coords={"chain": ("point", chain), "step": ("point", step),
                                    "excitation_omega": ("point", x, parameter_attrs(OMEGA))})


def _legend_texts(ax) -> list[str]:
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg else []


def test_orbit_diagram_panels_labels_and_passes():
    fig = orbit_diagram_figure(diagram(40, 50, lyapunov=True), param=OMEGA)
    try:
        points, exponents = fig.axes  # two panels, no twin axis
        assert points.get_shared_x_axes().joined(points, exponents)
        assert exponents.get_xlabel() == "excitation frequency omega [rad/s]"
        assert points.get_ylabel().endswith("[m]")
        assert exponents.get_ylabel() == r"$\lambda_1$ [1/s]"
        assert _legend_texts(points) == ["up pass", "down pass"]
        assert any("flagged" in t for t in _legend_texts(exponents))
        assert points.get_xlabel() == ""  # the shared x axis is labelled once, below
    finally:
        plt.close(fig)


def test_orbit_diagram_without_exponents_is_one_panel():
    fig = orbit_diagram_figure(diagram(10, 20, lyapunov=False), param=OMEGA)
    try:
        (ax,) = fig.axes
        assert ax.get_xlabel() == "excitation frequency omega [rad/s]"
    finally:
        plt.close(fig)


def test_orbit_diagram_reads_a_file_with_the_old_dotted_coordinate():
    ds = diagram(5, 4, lyapunov=False).rename({"excitation_omega": OMEGA})
    fig = orbit_diagram_figure(ds, param=OMEGA)
    plt.close(fig)


def test_two_million_points_are_small_and_translucent():
    ds = diagram(1000, 1000, lyapunov=True)  # 2000 points x 1000 samples = 2e6
    assert ds["l1"].size == 2_000_000
    size, alpha = point_style(ds["l1"].size)
    assert 0.5 <= size <= 1.0 and 0.05 <= alpha <= 0.15
    few_size, few_alpha = point_style(2000)
    assert few_size == 3.0 and few_alpha == 0.9
    fig = orbit_diagram_figure(ds, param=OMEGA)
    try:
        lines = [ln for ln in fig.axes[0].get_lines() if ln.get_xdata().size > 1000]
        assert len(lines) == 2 and sum(ln.get_xdata().size for ln in lines) == 2_000_000
        for ln in lines:
            assert ln.get_markersize() == size and ln.get_alpha() == alpha
            assert ln.get_rasterized()  # a vector PDF keeps 2e6 points as one image
    finally:
        plt.close(fig)


def test_fresh_chains_are_named_as_such():
    x = np.array([1.0, 2.0, 3.0])
    ds = xr.Dataset(coords={"chain": ("point", [0, 1, 2]), "step": ("point", [0, 0, 0])})
    assert set(chain_labels(ds, x).values()) == {"fresh start at each value"}


def test_poincare_figure_labels_and_point_size():
    rng = np.random.default_rng(1)
    pts, orbit = rng.standard_normal((5000, 8)), rng.standard_normal((2000, 8))
    fig = poincare_figure(pts, orbit, title="x" * 200, section_label="stroboscopic")
    try:
        a, b, c = fig.axes
        assert a.get_xlabel() == r"$\varphi_1$ [rad]" and a.get_ylabel().endswith("[rad/s]")
        assert b.get_xlabel() == r"$l_1$ [m]" and c.get_ylabel().endswith("[m/s]")
        size = a.collections[0].get_sizes()[0]
        assert size == pytest.approx(4.0 * (300 / 5000) ** 0.5)  # ~1 pt^2, not a 1 px speck
        assert fig.get_layout_engine() is not None  # constrained: labels do not collide
        fig.canvas.draw()
        boxes = [ax.get_tightbbox() for ax in fig.axes]
        for left, right in zip(boxes, boxes[1:]):
            assert left.x1 <= right.x0 + 1  # neighbouring panels' labels apart
    finally:
        plt.close(fig)


def test_lyapunov_range_from_the_settled_part():
    t = np.linspace(0.01, 100.0, 2000)
    # an estimate that starts at +-50 1/s and settles on 0.03 and -0.2 1/s
    running = np.stack([0.03 + 50 * np.exp(-t / 0.05), -0.2 - 50 * np.exp(-t / 0.05)], 1)
    exps, err = np.array([0.03, -0.2]), np.array([0.002, 0.003])
    lo, hi = converged_range(t, running, exps, err)
    assert -0.35 < lo < -0.2 and 0.03 < hi < 0.15
    fig = lyapunov_figure(t, running, exponents=exps, error=err,
                          flagged=np.array([False, True]))
    try:
        (ax,) = fig.axes
        assert ax.get_ylim() == pytest.approx((lo, hi))
        assert ax.get_xlabel() == "averaging time [s]" and ax.get_ylabel().endswith("[1/s]")
        texts = _legend_texts(ax)
        assert texts[0].startswith(r"$\lambda_1$") and "(flagged)" in texts[1]
    finally:
        plt.close(fig)


def _tracks(calibrated: bool) -> xr.Dataset:
    t = np.arange(30) / 30.0
    data = {}
    for k, u0 in (("slider", 300.0), ("m1", 320.0), ("m2", 340.0)):
        data[f"u_{k}"] = ("time", u0 + 10 * np.sin(t))
        data[f"v_{k}"] = ("time", 100.0 + u0 / 3 + 5 * np.cos(t))
    if calibrated:
        for xn, yn in (("x_slider", "y_slider"), ("x1", "y1"), ("x2", "y2")):
            data[xn] = ("time", 0.01 * np.sin(t))
            data[yn] = ("time", 0.5 + 0.01 * np.cos(t))
    return xr.Dataset(data, coords={"time": t},
                      attrs={"marker_names": "slider m1 m2", "video": "rig.mp4"})


def test_tracking_figure_against_truth():
    ds = _tracks(calibrated=True)
    truth = {"time": ds.time.values, **{v: ds[v].values + 0.5 for v in ds.data_vars}}
    fig = tracking_figure(ds, truth)
    try:
        axes = [ax for ax in fig.axes if ax.axison]
        assert len(fig.axes) == 8 and len(axes) == 7  # 3 markers x 2 + the error panel
        assert axes[0].get_ylabel() == "slider X [m]" and axes[3].get_ylabel() == \
            "m1 Y (down) [m]"
        assert _legend_texts(axes[0]) == ["slider tracked", "slider truth"]
        error = axes[-1]
        assert error.get_ylabel() == "tracking error [px]"
        assert [t.split(":")[0] for t in _legend_texts(error)] == ["slider", "m1", "m2"]
        assert error.get_xlabel() == "time [s]"
        assert "ground truth" in fig._suptitle.get_text()
    finally:
        plt.close(fig)


def test_tracking_figure_in_pixels_without_calibration_or_truth():
    fig = tracking_figure(_tracks(calibrated=False))
    try:
        assert len(fig.axes) == 6
        assert fig.axes[0].get_ylabel() == "slider u (right) [px]"
        assert "no ground truth" in fig._suptitle.get_text()
    finally:
        plt.close(fig)
