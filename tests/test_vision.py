"""Vision tracking against synthetic videos whose true marker trajectories are known."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pendulab.vision import (
    DEFAULT_MARKERS,
    CameraCalibration,
    MarkerSet,
    TwoPointCalibration,
    VisionError,
    derive_coordinates,
    detect_frame,
    load_calibration,
    load_markers,
    summarize,
    track_main,
    track_video,
    write_calibration,
    write_tracks,
)
from pendulab.vision.synthetic import (
    NTSC_FPS,
    SyntheticVideo,
    default_camera,
    fig08_motion,
    make_fig08_video,
    marker_positions,
    render_frames,
)

N_FRAMES = 150  # 2.5 s at 59.94 fps: more than one period of every motion in fig08_motion
HIDDEN = np.arange(40, 50)  # frames in which m2 is covered by a grey rectangle
L20 = 1.0


@pytest.fixture(scope="module")
def fig08(tmp_path_factory: pytest.TempPathFactory) -> tuple[SyntheticVideo, xr.Dataset]:
    """The Fig. 8 rig at 640 x 480, H.264 yuv420p, with m2 hidden in frames ``HIDDEN``."""
    d = tmp_path_factory.mktemp("fig08")
    sv = make_fig08_video(d / "fig08.mp4", N_FRAMES, hide={"m2": HIDDEN})
    return sv, track_video(sv.path, calibration=sv.calibration, l20=L20)


def _px_rms(ds: xr.Dataset, sv: SyntheticVideo, name: str, frames: np.ndarray) -> float:
    du = ds[f"u_{name}"].values[frames] - sv.pixels[name][frames, 0]
    dv = ds[f"v_{name}"].values[frames] - sv.pixels[name][frames, 1]
    return float(np.sqrt(np.mean(du**2 + dv**2)))


# ---------------------------------------------------------------- calibration


def test_camera_project_unproject_invert() -> None:
    cam = CameraCalibration.from_origin_pixel(640, 480, 45.0, 2.2, (319.5, 30.0))
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1.0, 1.5, size=(200, 2))
    np.testing.assert_allclose(cam.unproject(cam.project(pts)), pts, atol=1e-12)
    uv = rng.uniform(0, 640, size=(50, 2))
    np.testing.assert_allclose(cam.project(cam.unproject(uv)), uv, atol=1e-9)
    # O is where the file says; the plane scale is f / D with f = (H / 2) / tan(fovy / 2).
    np.testing.assert_allclose(cam.project([0.0, 0.0]), [319.5, 30.0], atol=1e-12)
    f = 240.0 / math.tan(math.radians(22.5))
    assert cam.metres_per_pixel == pytest.approx(2.2 / f, rel=1e-12)
    # Off the plane (z towards the camera) a point looks farther from the optical axis.
    axis_px = np.asarray(cam.principal_point)
    p3 = np.array([[0.5, 0.5, 0.1]])
    near = np.linalg.norm(cam.project(p3) - axis_px)
    far = np.linalg.norm(cam.project(p3[:, :2]) - axis_px)
    assert near == pytest.approx(far * 2.2 / 2.1, rel=1e-12)
    np.testing.assert_allclose(cam.unproject(cam.project(p3), z=0.1), p3[:, :2], atol=1e-12)


def test_two_point_scale_and_origin() -> None:
    cal = TwoPointCalibration((100.0, 200.0), (500.0, 200.0), 0.8, (320.0, 40.0))
    assert cal.metres_per_pixel == pytest.approx(0.002)
    np.testing.assert_allclose(cal.to_model([[320.0, 40.0], [420.0, 140.0]]), [[0, 0], [0.2, 0.2]])
    pts = np.random.default_rng(2).normal(size=(20, 2))
    np.testing.assert_allclose(cal.to_model(cal.to_pixels(pts)), pts, atol=1e-12)


@pytest.mark.parametrize(
    "calibration",
    [
        TwoPointCalibration((10.0, 20.0), (30.0, 60.0), 0.25, (5.0, 6.0)),
        CameraCalibration(320, 240, 60.0, 1.5, (0.1, 0.4)),
    ],
)
def test_calibration_toml_roundtrip(tmp_path: Path, calibration: object) -> None:
    path = write_calibration(calibration, tmp_path / "cal.toml")  # type: ignore[arg-type]
    assert load_calibration(path) == calibration


def test_camera_origin_and_look_at_agree(tmp_path: Path) -> None:
    cam = default_camera()
    (tmp_path / "o.toml").write_text(
        "[camera]\nwidth = 640\nheight = 480\nfovy_deg = 45\ndistance = 2.2\n"
        f"origin = [{cam.origin_pixel[0]}, {cam.origin_pixel[1]}]\n"
    )
    got = load_calibration(tmp_path / "o.toml")
    assert isinstance(got, CameraCalibration)
    np.testing.assert_allclose(got.look_at, cam.look_at, atol=1e-12)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (
            "[two_point]\np1 = [10, 10]\np2 = [10, 10]\ndistance = 0.5\norigin = [0, 0]\n",
            "coincide",
        ),
        ("[two_point]\np1 = [10, 10]\np2 = [90, 10]\ndistance = -1\norigin = [0, 0]\n", "distance"),
        ("[two_point]\np1 = [10, 10]\np2 = [90, 10]\ndistance = 1\n", "origin"),
        ("[camera]\nwidth = 640\nheight = 480\nfovy_deg = 45\ndistance = 2\n", "exactly one"),
        (
            "[camera]\nwidth = 640\nheight = 480\nfovy_deg = 190\ndistance = 2\nlook_at = [0, 0]\n",
            "fovy_deg",
        ),
        (
            "[camera]\nwidth = 64.5\nheight = 48\nfovy_deg = 45\ndistance = 2\nlook_at = [0, 0]\n",
            "width",
        ),
        ("[lens]\nf = 1\n", "exactly one table"),
        ("[two_point\n", "not valid TOML"),
    ],
)
def test_bad_calibration_files(tmp_path: Path, text: str, needle: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(VisionError, match=needle) as exc:
        load_calibration(path)
    assert "bad.toml" in str(exc.value)


def test_coincident_points_object_is_rejected() -> None:
    with pytest.raises(VisionError, match="coincide"):
        TwoPointCalibration((5.0, 5.0), (5.2, 5.0), 0.5, (0.0, 0.0))


# ---------------------------------------------------------------- markers


def test_markers_toml_loads_and_overrides(tmp_path: Path) -> None:
    path = tmp_path / "markers.toml"
    path.write_text(
        "l20 = 0.75\n[markers.slider]\nhsv_low = [40, 100, 50]\nhsv_high = [80, 255, 255]\n"
        "[markers.m1]\nhsv_low = [172, 90, 50]\nhsv_high = [8, 255, 255]\nmin_area = 3\n"
    )
    ms = load_markers(path)
    assert ms.names == ("slider", "m1") and ms.l20 == 0.75
    assert ms["m1"].hue_wraps and ms["m1"].min_area == 3.0
    assert ms["m1"].rgb == DEFAULT_MARKERS["m1"].rgb
    assert load_markers(path, l20=1.2).l20 == 1.2


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[markers.slider\n", "not valid TOML"),
        ("[markers.slider]\nhsv_low = [1, 2, 3]\nhsv_high = [9, 255, 255]\n", "'m1' is required"),
        ("[markers.m1]\nhsv_low = [1, 2]\nhsv_high = [9, 255, 255]\n", "markers.m1.hsv_low"),
        ("[markers.m1]\nhsv_low = [1, 2, 3]\nhsv_high = [200, 255, 255]\n", "0..179"),
        ("[markers.m1]\nhsv_low = [1, 2, 3]\nhsv_high = [9, 255, 255]\nhue = 3\n", "unknown key"),
        ("[markers.m3]\nhsv_low = [1, 2, 3]\nhsv_high = [9, 255, 255]\n", "unknown marker"),
        ("[markers.m1]\nhsv_low = [1, 200, 3]\nhsv_high = [9, 100, 255]\n", "S range is empty"),
        ("l20 = 'long'\n[markers.m1]\nhsv_low = [1, 2, 3]\nhsv_high = [9, 255, 255]\n", "l20"),
    ],
)
def test_malformed_markers_toml(tmp_path: Path, text: str, needle: str) -> None:
    path = tmp_path / "markers.toml"
    path.write_text(text)
    with pytest.raises(VisionError, match=needle):
        load_markers(path)


def test_missing_markers_file(tmp_path: Path) -> None:
    with pytest.raises(VisionError, match="does not exist"):
        load_markers(tmp_path / "nope.toml")


# ---------------------------------------------------------------- geometry and detection


def test_derive_coordinates_inverts_marker_positions() -> None:
    t = np.linspace(0.0, 3.0, 101)
    c = fig08_motion(t)
    xy = marker_positions(c["X0"], c["l1"], c["phi1"], c["phi2"], c["l2"], L20)
    d = derive_coordinates(xy, L20)
    for k in ("X0", "l1", "phi1", "phi2", "l2"):
        np.testing.assert_allclose(d[k], c[k], atol=1e-12, err_msg=k)


def test_detector_subpixel_on_uncompressed_frames() -> None:
    """No codec: what the centre estimator itself achieves on anti-aliased discs."""
    rng = np.random.default_rng(3)
    n = 40
    # Markers on separate thirds of the frame so they never touch; sub-pixel random centres.
    pix = {
        k: np.column_stack([rng.uniform(30 + 200 * i, 200 * i + 170, n), rng.uniform(30, 450, n)])
        for i, k in enumerate(("slider", "m1", "m2"))
    }
    err = {k: [] for k in pix}
    err_mask = {k: [] for k in pix}
    mask_markers = MarkerSet(
        {s.name: dataclasses.replace(s, centre="mask") for s in DEFAULT_MARKERS}
    )
    for i, rgb in enumerate(render_frames(pix, links=False)):
        bgr = np.ascontiguousarray(rgb[:, :, ::-1])
        for dets, store in (
            (detect_frame(bgr, DEFAULT_MARKERS), err),
            (detect_frame(bgr, mask_markers), err_mask),
        ):
            for k, det in dets.items():
                assert det.found
                store[k].append(np.hypot(det.u - pix[k][i, 0], det.v - pix[k][i, 1]))
    for k in pix:
        rms = float(np.sqrt(np.mean(np.square(err[k]))))
        # Rounding the centre to whole pixels would give ~0.4 px RMS: 0.1 px proves sub-pixel.
        assert rms < 0.1, (k, rms)
        assert float(np.sqrt(np.mean(np.square(err_mask[k])))) < 0.2


# ---------------------------------------------------------------- acceptance: Fig. 8 video


def test_fig08_track_accuracy(fig08: tuple[SyntheticVideo, xr.Dataset]) -> None:
    sv, ds = fig08
    assert ds.sizes["time"] == N_FRAMES
    assert ds.attrs["fps"] == pytest.approx(float(NTSC_FPS), rel=1e-9)
    np.testing.assert_allclose(ds.time.values, np.arange(N_FRAMES) * 1001 / 60000, rtol=1e-9)
    mm_per_px = 1e3 * sv.calibration.metres_per_pixel
    visible = {k: np.flatnonzero(~sv.hidden[k]) for k in sv.pixels}
    for k in ("slider", "m1", "m2"):
        rms = _px_rms(ds, sv, k, visible[k])
        print(f"{k}: {rms:.3f} px RMS = {rms * mm_per_px:.2f} mm at {mm_per_px:.2f} mm/px")
        # Acceptance is 0.5 px; measured ~0.08 px, so 0.25 px catches a regression of the
        # sub-pixel estimator (a 0.3 px bias fails it) long before the acceptance would.
        assert rms < 0.25, (k, rms)
    phi1 = float(np.sqrt(np.mean((ds.phi1.values - sv.coordinates["phi1"]) ** 2)))
    v2 = visible["m2"]
    phi2 = float(np.sqrt(np.mean((ds.phi2.values[v2] - sv.coordinates["phi2"][v2]) ** 2)))
    print(f"phi1 {phi1:.4f} rad RMS, phi2 {phi2:.4f} rad RMS")
    assert phi1 < 0.01 and phi2 < 0.01
    for k, tol in (("X0", 2e-3), ("l1", 2e-3), ("l2", 3e-3)):
        good = v2 if k == "l2" else slice(None)
        err = np.sqrt(np.mean((ds[k].values[good] - sv.coordinates[k][good]) ** 2))
        assert err < tol, (k, err)
    for name, (xn, yn) in {"m1": ("x1", "y1"), "m2": ("x2", "y2")}.items():
        good = visible[name]
        np.testing.assert_allclose(ds[xn].values[good], sv.model[name][good, 0], atol=5e-3)
        np.testing.assert_allclose(ds[yn].values[good], sv.model[name][good, 1], atol=5e-3)


def test_hidden_marker_is_nan_and_counted(
    fig08: tuple[SyntheticVideo, xr.Dataset], tmp_path: Path
) -> None:
    sv, ds = fig08
    found = ds.found_m2.values
    np.testing.assert_array_equal(np.flatnonzero(~found), HIDDEN)
    assert ds.attrs["n_found_m2"] == N_FRAMES - HIDDEN.size
    for k in ("u_m2", "v_m2", "x2", "y2", "phi2", "l2", "L2"):
        assert np.isnan(ds[k].values[HIDDEN]).all(), k
        assert np.isfinite(np.delete(ds[k].values, HIDDEN)).all(), k
    for k in ("slider", "m1"):
        assert ds[f"found_{k}"].values.all() and ds.attrs[f"n_found_{k}"] == N_FRAMES
    assert np.isfinite(ds.phi1.values).all() and np.isfinite(ds.l1.values).all()
    assert "missing in 10: 40-49" in summarize(ds)


def test_occlusion_changes_nothing_else(tmp_path: Path) -> None:
    """Lossless H.264 (crf 0): with and without m1 covered, every other value is identical.

    (With lossy coding the occlusion changes the encoder's decisions in neighbouring frames too,
    which moves the other markers by up to ~0.2 px; that is the codec, not the tracker.)
    """
    n, hidden = 40, np.arange(10, 16)
    covered = make_fig08_video(tmp_path / "covered.mp4", n, hide={"m1": hidden}, crf=0)
    clear = make_fig08_video(tmp_path / "clear.mp4", n, crf=0)
    a = track_video(covered.path, calibration=covered.calibration, l20=L20)
    b = track_video(clear.path, calibration=clear.calibration, l20=L20)
    keep = np.setdiff1d(np.arange(n), hidden)
    np.testing.assert_array_equal(np.flatnonzero(~a.found_m1.values), hidden)
    assert a.attrs["n_found_m1"] == n - hidden.size and b.attrs["n_found_m1"] == n
    for k in ("u_m1", "v_m1", "l1", "phi1", "phi2", "l2"):  # everything that needs m1
        assert np.isnan(a[k].values[hidden]).all(), k
        np.testing.assert_array_equal(a[k].values[keep], b[k].values[keep], err_msg=k)
    for k in ("u_slider", "v_slider", "X0", "u_m2", "v_m2", "found_m2"):
        np.testing.assert_array_equal(a[k].values, b[k].values, err_msg=k)


def test_write_tracks_roundtrip_and_track_main(
    fig08: tuple[SyntheticVideo, xr.Dataset], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sv, ds = fig08
    out = write_tracks(ds, tmp_path / "tracks.nc")
    back = xr.open_dataset(out, engine="h5netcdf")
    assert back.found_m2.dtype == bool
    xr.testing.assert_allclose(back.load(), ds)
    assert back.attrs["n_found_m2"] == ds.attrs["n_found_m2"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tracks.nc"]  # no temp file left
    cal = write_calibration(sv.calibration, tmp_path / "cal.toml")
    assert track_main(str(sv.path), None, str(cal), str(tmp_path / "t2.nc"), l20=L20) == 0
    assert "m2     found in 140/150" in capsys.readouterr().out
    again = xr.open_dataset(tmp_path / "t2.nc", engine="h5netcdf").load()
    np.testing.assert_allclose(again.phi1.values, ds.phi1.values)


def test_without_calibration_only_angles(fig08: tuple[SyntheticVideo, xr.Dataset]) -> None:
    sv, ds = fig08
    px = track_video(sv.path)
    assert "l1" not in px and "x1" not in px and px.attrs["calibration"] == "none"
    np.testing.assert_allclose(px.phi1.values, ds.phi1.values, atol=1e-12)


# ---------------------------------------------------------------- bad input


def test_missing_video(tmp_path: Path) -> None:
    with pytest.raises(VisionError, match="does not exist"):
        track_video(tmp_path / "missing.mp4")


def test_not_a_video(tmp_path: Path) -> None:
    path = tmp_path / "notes.mp4"
    path.write_text("this is not a video\n" * 100)
    with pytest.raises(VisionError, match="notes.mp4"):
        track_video(path)


def test_marker_colour_never_found(
    fig08: tuple[SyntheticVideo, xr.Dataset], tmp_path: Path
) -> None:
    sv, _ = fig08
    path = tmp_path / "markers.toml"
    # Yellow (hue ~30) does not occur in the video: m1's thresholds are wrong.
    path.write_text(
        "[markers.slider]\nhsv_low = [45, 120, 60]\nhsv_high = [75, 255, 255]\n"
        "[markers.m1]\nhsv_low = [25, 120, 60]\nhsv_high = [35, 255, 255]\n"
    )
    with pytest.raises(VisionError, match=r"marker 'm1' was not found in any of the 150 frames"):
        track_video(sv.path, path)
