"""``pendulab demo``: the main job, in one folder.

1. the default scenario (``engine_agreement``: the Fig. 9 rig, 5 s) on the reference backend and
   on every engine: ``trajectory.nc`` and Fig. 12-style plots per backend, an overlay plot;
2. a MuJoCo video of the rig with the paper's coloured markers (plus its camera calibration and
   the true marker pixels);
3. the vision round trip: the markers tracked in that video and compared with the truth;
4. the validation report (every engine against the reference) as ``report.html``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

DEFAULT_SCENARIO = "engine_agreement"


def _say(msg: str) -> None:
    print(f"[demo] {msg}", flush=True)


def run_backends(scenario, outdir: Path) -> dict:
    import pendulab
    from pendulab.plots import trajectory_plots
    from pendulab.registry import backend_names
    from pendulab.trajectory import write_trajectory

    runs = {}
    for name in backend_names():
        t0 = time.perf_counter()
        ds = pendulab.simulate(scenario, backend=name)
        d = outdir / name
        d.mkdir(parents=True, exist_ok=True)
        write_trajectory(ds, d / "trajectory.nc")
        trajectory_plots(ds, d)
        runs[name] = ds
        _say(f"{name:10s} {ds.attrs['status']:10s} {time.perf_counter() - t0:6.1f} s wall")
    return runs


def overlay_plot(runs: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    ref = runs["reference"]
    for name, ds in runs.items():
        for ax, v in zip(axes[:2], ("l1", "phi1")):
            ax.plot(ds["time"], ds[v], lw=0.8, label=name, ls="-" if name == "reference" else "--")
        if name != "reference":
            n = min(ds.sizes["time"], ref.sizes["time"])
            err = np.max([np.hypot(ds[f"x{b}"].values[:n] - ref[f"x{b}"].values[:n],
                                   ds[f"y{b}"].values[:n] - ref[f"y{b}"].values[:n])
                          for b in ("M", "1", "2")], axis=0)
            axes[2].semilogy(ds["time"].values[:n], np.maximum(err, 1e-12), lw=0.8, label=name)
    axes[0].set_ylabel("l1 [m]")
    axes[1].set_ylabel("phi1 [rad]")
    axes[2].set_ylabel("position error [m]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def video_round_trip(scenario, outdir: Path, seconds: float) -> dict:
    from pendulab.backends.mujoco.render import render_video
    from pendulab.vision import track_video, write_tracks

    video = outdir / "rig.mp4"
    info = render_video(scenario, video, fps=30, size=(640, 480), seconds=seconds, markers=True)
    _say(f"video {video} ({info.get('frames')} frames)")
    calib = video.with_suffix(".calibration.toml")
    tracks = track_video(video, calibration=calib, l20=scenario.rig.l20)
    write_tracks(tracks, outdir / "tracks.nc")
    truth_csv = video.with_suffix(".truth.csv")
    summary: dict = {"video": str(video), "frames": info.get("frames")}
    if truth_csv.exists():
        import pandas as pd

        truth = pd.read_csv(truth_csv, comment="#")
        n = min(len(truth), tracks.sizes["time"])
        errs = {}
        for marker, (u, v) in {"slider": ("u_slider", "v_slider"), "m1": ("u_m1", "v_m1"),
                               "m2": ("u_m2", "v_m2")}.items():
            if u in truth and u in tracks:
                du = tracks[u].values[:n] - truth[u].values[:n]
                dv = tracks[v].values[:n] - truth[v].values[:n]
                errs[marker] = float(np.sqrt(np.nanmean(du**2 + dv**2)))
        summary["rms_px"] = errs
        mpp = float(tracks.attrs.get("metres_per_pixel", np.nan))
        summary["rms_mm"] = {k: v * mpp * 1e3 for k, v in errs.items()}
    _say(f"vision round trip: {json.dumps(summary.get('rms_px', {}))} px RMS")
    return summary


def run_demo(outdir: Path, quick: bool = False) -> int:
    from pendulab.output import staged_output
    from pendulab.scenario import load_scenario

    name = f"{DEFAULT_SCENARIO}:quick" if quick else DEFAULT_SCENARIO
    sc = load_scenario(name)
    t_start = time.perf_counter()
    with staged_output(outdir, merge=True) as stage:
        _say(f"scenario {sc.full_name}: {sc.description}")
        runs = run_backends(sc, stage / "backends")
        overlay_plot(runs, stage / "engines_overlay.png")
        summary = {"scenario": sc.full_name, "backends": {
            k: {"status": v.attrs["status"], "wall_time": v.attrs["wall_time"]}
            for k, v in runs.items()}}
        summary["vision"] = video_round_trip(sc, stage, seconds=1.0 if quick else 3.0)
        from pendulab.validation.report import write_report
        from pendulab.validation.suite import run_validation

        _say("validation suite (every engine against the reference) ...")
        results = run_validation([name], "all", {}, full=False)
        write_report(results, stage / "report.html")
        (stage / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    _say(f"done in {time.perf_counter() - t_start:.0f} s: see {outdir}/report.html")
    return 0
