"""Vision on rendered videos where the truth is known: MuJoCo renders the Fig. 8 scenario with
the paper's coloured markers, pendulab.vision tracks them, and the tracks are compared with the
true projected marker positions and the simulated phi1."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import pendulab
from pendulab.backends.mujoco.render import render_video
from pendulab.vision import VisionError, track_video


@pytest.fixture(scope="module")
def fig08_video(tmp_path_factory):
    out = tmp_path_factory.mktemp("vision") / "fig08.mp4"
    sc = pendulab.load_scenario("fig08_friction:quick")
    info = render_video(sc, out, fps=30, size=(640, 480), seconds=2.0, markers=True)
    return sc, info


def test_rendered_fig08_tracks_within_half_a_pixel(fig08_video):
    sc, info = fig08_video
    video = info["video"]
    tracks = track_video(video, calibration=info["calibration"], l20=sc.rig.l20)
    truth = pd.read_csv(info["truth"], comment="#")
    n = len(truth)
    assert tracks.sizes["time"] == n == info["frames"] == 60
    mpp = float(tracks.attrs["metres_per_pixel"])
    for m in ("slider", "m1", "m2"):
        du = tracks[f"u_{m}"].values - truth[f"u_{m}"].values
        dv = tracks[f"v_{m}"].values - truth[f"v_{m}"].values
        rms = float(np.sqrt(np.mean(du**2 + dv**2)))
        print(f"{m}: {rms:.3f} px RMS = {rms * mpp * 1e3:.2f} mm")
        assert rms < 0.5, m
    # the derived angle against the simulated one (MuJoCo's own trajectory at the frame times)
    ds = pendulab.simulate(sc, backend="mujoco", t_eval=truth["time"].values)
    err = tracks["phi1"].values - ds["phi1"].values
    rms_phi = float(np.sqrt(np.mean(err**2)))
    print(f"phi1: {rms_phi:.4f} rad RMS")
    assert rms_phi < 0.01


def test_hidden_marker_gives_nan_and_a_count(fig08_video, tmp_path):
    import cv2
    import imageio.v2 as imageio

    sc, info = fig08_video
    truth = pd.read_csv(info["truth"], comment="#")
    frames = imageio.mimread(str(info["video"]), memtest=False)
    hidden = set(range(20, 30))
    for k in hidden:
        u, v = truth["u_m1"][k], truth["v_m1"][k]
        cv2.rectangle(frames[k], (int(u) - 14, int(v) - 14), (int(u) + 14, int(v) + 14),
                      (128, 128, 128), -1)
    video = tmp_path / "hidden.mp4"
    imageio.mimwrite(str(video), frames, fps=30, codec="libx264", quality=8,
                     macro_block_size=1)
    tracks = track_video(video, calibration=info["calibration"], l20=sc.rig.l20)
    found = tracks["found_m1"].values
    assert not found[sorted(hidden)].any()
    assert found[[k for k in range(len(found)) if k not in hidden]].all()
    assert np.isnan(tracks["u_m1"].values[sorted(hidden)]).all()
    assert np.isnan(tracks["phi1"].values[sorted(hidden)]).all()
    assert int(tracks.attrs["n_found_m1"]) == len(found) - len(hidden)
    assert tracks["found_slider"].values.all() and tracks["found_m2"].values.all()


def test_bad_video_inputs_are_clean_errors(tmp_path):
    with pytest.raises(VisionError):
        track_video(tmp_path / "missing.mp4")
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all")
    with pytest.raises(VisionError):
        track_video(junk)
