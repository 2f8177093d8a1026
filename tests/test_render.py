"""Off-screen rendering: video size / fps / frame count, calibration and marker truth, errors."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
cv2 = pytest.importorskip("cv2")
render = pytest.importorskip("pendulab.backends.mujoco.render")

from pendulab.backends.mujoco.render import RenderError, render_video  # noqa: E402


def _video_props(path):
    cap = cv2.VideoCapture(str(path))
    props = (cap.get(cv2.CAP_PROP_FPS), int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
             int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    frames = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(f)
    cap.release()
    return props, frames


def _gl_available() -> bool:
    try:
        ctx, _ = render.gl_context(16, 16)
        ctx.free()
        return True
    except RenderError:
        return False


needs_gl = pytest.mark.skipif(not _gl_available(), reason="no off-screen GL (libEGL/OSMesa)")


@needs_gl
def test_video_has_requested_size_fps_frames_and_true_marker_pixels(tmp_path):
    from pendulab.vision.calibration import load_calibration
    from pendulab.vision.markers import DEFAULT_MARKERS

    out = render_video("engine_agreement", tmp_path / "rig.mp4", fps=20, size=(320, 240),
                       seconds=0.5)
    (fps, w, h), frames = _video_props(out["video"])
    assert (fps, w, h) == (20.0, 320, 240)
    assert len(frames) == 10 == out["frames"]
    cal = load_calibration(out["calibration"])
    truth = np.genfromtxt(out["truth"], delimiter=",", names=True, skip_header=1)
    assert truth.size == 10
    # the calibration maps the true model positions onto the true pixels
    uv = cal.to_pixels(np.column_stack([truth["x1"], truth["y1"]]))
    assert np.allclose(uv, np.column_stack([truth["u_m1"], truth["v_m1"]]), atol=1e-6)
    # and the rendered markers sit where the truth says (colour-mask centroid, < 1 px)
    for k in (0, 9):
        hsv = cv2.cvtColor(frames[k], cv2.COLOR_BGR2HSV)
        for name in ("slider", "m2"):
            spec = DEFAULT_MARKERS[name]
            mask = cv2.inRange(hsv, np.array(spec.hsv_low), np.array(spec.hsv_high))
            ys, xs = np.nonzero(mask)
            assert xs.size > 10, name
            assert abs(xs.mean() - truth[f"u_{name}"][k]) < 1.0
            assert abs(ys.mean() - truth[f"v_{name}"][k]) < 1.0


@needs_gl
def test_five_seconds_at_30_fps_within_two_minutes(tmp_path):
    out = render_video("engine_agreement", tmp_path / "rig.mp4", fps=30, size=(640, 480),
                       seconds=5.0, markers=False)
    (fps, w, h), frames = _video_props(out["video"])
    assert (fps, w, h, len(frames)) == (30.0, 640, 480, 150)
    assert out["wall_time"] < 120
    assert "calibration" not in out


def test_user_errors(tmp_path):
    with pytest.raises(RenderError, match="size"):
        render_video("engine_agreement:quick", tmp_path / "a.mp4", size=(641, 480))
    with pytest.raises(RenderError, match="fps"):
        render_video("engine_agreement:quick", tmp_path / "a.mp4", fps=0)
    with pytest.raises(RenderError, match=".mp4"):
        render_video("engine_agreement:quick", tmp_path / "a.avi")
    assert not list(tmp_path.iterdir())


@needs_gl
def test_unknown_camera_is_named(tmp_path):
    with pytest.raises(RenderError, match="front"):
        render_video("engine_agreement:quick", tmp_path / "a.mp4", camera="nope")
    assert not (tmp_path / "a.mp4").exists()


def test_missing_gl_libraries_name_the_debian_packages(monkeypatch):
    monkeypatch.setattr(render.ctypes.util, "find_library", lambda name: None)
    with pytest.raises(RenderError) as exc:
        render.gl_context(64, 64)
    msg = str(exc.value)
    assert "libEGL.so.1" in msg and "libegl1" in msg and "libosmesa6" in msg


@needs_gl
def test_render_cli(tmp_path):
    from pendulab.cli import main

    out = tmp_path / "v.mp4"
    rc = main(["--no-progress", "render", "engine_agreement:quick", "-o", str(out),
               "--seconds", "0.2", "--size", "160x120", "--fps", "10", "--markers"])
    assert rc == 0 and out.exists() and (tmp_path / "v.calibration.toml").exists()
    assert main(["render", "engine_agreement:quick", "-o", str(out), "--size", "big"]) == 2



@needs_gl
def test_every_part_of_the_rig_stays_in_the_front_frame_for_the_whole_run(tmp_path):
    import pendulab
    from pendulab.vision.calibration import load_calibration

    sc = pendulab.load_scenario("engine_agreement:quick")
    size = (320, 240)
    # one frame: the calibration of the camera the video uses, and the markers drawn in it
    out = render_video(sc, tmp_path / "one.mp4", fps=10, size=size, seconds=0.1)
    (_, w, h), frames = _video_props(out["video"])
    assert (w, h, len(frames)) == (*size, 1)
    cal = load_calibration(out["calibration"])
    truth = np.genfromtxt(out["truth"], delimiter=",", names=True, skip_header=1)
    u, v = int(round(float(truth["u_m1"]))), int(round(float(truth["v_m1"])))
    b, g, r = (int(c) for c in frames[0][v, u])
    assert r > 150 and g < 90 and b < 90, "the red m1 marker is drawn where the truth says"
    # every part at every sample time of the run, projected with the same camera
    ext = render.body_pixel_extents(sc, size)
    assert set(ext) == {"M", "m1", "m2", "slider", "pulley_O1", "pulley_O2", "coil_upper",
                        "coil_lower"}
    for part, (u_min, u_max, v_min, v_max) in ext.items():
        assert 0 <= u_min < u_max <= w - 1 and 0 <= v_min < v_max <= h - 1, (part, ext[part])
    # the whole rig fills the frame's height: M hangs 3.5 m below the pulleys
    assert ext["M"][3] - ext["pulley_O1"][2] > 0.7 * h
    assert cal.width == w


@needs_gl
def test_part_extents_follow_the_run_not_only_its_start():
    ext = render.body_pixel_extents("engine_agreement:quick", (320, 240), times=[0.0])
    ext_run = render.body_pixel_extents("engine_agreement:quick", (320, 240))
    assert ext_run["m2"][1] - ext_run["m2"][0] > ext["m2"][1] - ext["m2"][0]


@pytest.mark.parametrize("name", ["engine_agreement", "engine_agreement:crank"])
def test_exported_mjcf_runs_alone_for_five_seconds_with_the_slider_on_its_rail(tmp_path, name):
    import mujoco

    import pendulab
    from pendulab.backends.mujoco.rig import export_mjcf, rail_half_length

    sc = pendulab.load_scenario(name)
    path = export_mjcf(sc, tmp_path / "rig.xml")
    header = path.read_text().split("-->", 1)[0]
    for says in ("forcing law", "pulley friction", "solenoid force", "X0(t)" if
                 sc.excitation.kind == "sine" else "alpha(t)"):
        assert says in header
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nu == 1
    slider = m.joint("slider_x")
    half = rail_half_length(sc)
    assert m.jnt_limited[slider.id] and np.allclose(m.jnt_range[slider.id], [-half, half])
    d = mujoco.MjData(m)
    adr = m.jnt_qposadr[slider.id]
    for ctrl in (None, 0.0):  # the keyframe's control, then the rail centre
        mujoco.mj_resetDataKeyframe(m, d, m.key("initial").id)
        if ctrl is not None:
            d.ctrl[:] = ctrl
        t_end = d.time + 5.0
        x = []
        while d.time < t_end:
            mujoco.mj_step(m, d, 100)
            x.append(d.qpos[adr])
        assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
        assert np.max(np.abs(x)) < half
    # the start value of the slider's coordinate is its model X0(t0)
    mujoco.mj_resetDataKeyframe(m, d, m.key("initial").id)
    mujoco.mj_forward(m, d)
    assert d.xpos[m.body("slider").id][0] == pytest.approx(d.qpos[adr], abs=1e-12)
