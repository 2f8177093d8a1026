"""``pendulab demo``: the main job, in one folder.

1. the default scenario (``engine_agreement``: the Fig. 9 rig, 5 s) on the reference backend and
   on every engine at its accurate options (the runs of the validation report, so the overlay
   and the report state the same settings): ``trajectory.nc`` and Fig. 12-style plots per
   backend, an overlay plot whose legend names each engine's settings;
2. a MuJoCo video of the rig with the paper's coloured markers (plus its camera calibration and
   the true marker pixels);
3. the vision round trip: the markers tracked in that video and compared with the truth;
4. the validation report (every engine against the reference) as ``report.html``, and a
   one-line verdict per engine on the terminal.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

DEFAULT_SCENARIO = "engine_agreement"


def _say(msg: str) -> None:
    print(f"[demo] {msg}", flush=True)


def write_backends(results, outdir: Path) -> dict:
    """Each backend's run of the validation's first scenario (the reference as the truth,
    every engine at the settings the report states): ``trajectory.nc`` and its plots under
    ``outdir/<backend>``; returns {backend: Trajectory}."""
    from pendulab.plots import trajectory_plots
    from pendulab.trajectory import write_trajectory

    sr = results.scenarios[0]
    runs = {"reference": sr.ref}
    runs.update({b: run.traj for b, run in sr.runs.items()
                 if b != "reference" and run.traj is not None})
    for name, ds in runs.items():
        d = outdir / name
        d.mkdir(parents=True, exist_ok=True)
        write_trajectory(ds, d / "trajectory.nc")
        trajectory_plots(ds, d)
        _say(f"{name:10s} {ds.attrs['status']:10s} {float(ds.attrs['wall_time']):6.1f} s wall")
    return runs


def overlay_figure(runs: dict, settings: dict[str, str]):
    """l1, phi1 and the largest position error of every engine against the reference, each
    backend in its colour; ``settings``: {backend: label of the options it ran at}, shown in
    the legend. Returns the matplotlib Figure."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from pendulab.colors import backend_color, backend_style

    fig = Figure(figsize=(10, 8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    ref = runs["reference"]
    for name, ds in runs.items():
        label = f"{name} ({settings[name]})" if settings.get(name) else name
        for ax, v in zip(axes[:2], ("l1", "phi1")):
            ax.plot(ds["time"], ds[v], label=label, **backend_style(name))
        if name != "reference":
            n = min(ds.sizes["time"], ref.sizes["time"])
            err = np.max([np.hypot(ds[f"x{b}"].values[:n] - ref[f"x{b}"].values[:n],
                                   ds[f"y{b}"].values[:n] - ref[f"y{b}"].values[:n])
                          for b in ("M", "1", "2")], axis=0)
            # the start is exact (shared initial state): no place for a zero on a log axis
            axes[2].semilogy(ds["time"].values[:n], np.where(err > 0, err, np.nan), lw=0.9,
                             color=backend_color(name), label=name)
    axes[0].set_ylabel("l1 [m]")
    axes[1].set_ylabel("phi1 [rad]")
    axes[2].set_ylabel("position error [m]")
    axes[2].set_xlabel("t [s]")
    axes[0].set_title(f"{ref.attrs.get('scenario', '')}: engines at their accurate options "
                      "(as in report.html)", fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
    # below the axes: the settings make the labels long
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", fontsize=7,
               ncol=2)
    return fig


def overlay_plot(runs: dict, path: Path, settings: dict[str, str]) -> Path:
    """:func:`overlay_figure` written as a PNG at ``path``."""
    overlay_figure(runs, settings).savefig(path, dpi=110)
    return path


def video_round_trip(scenario, outdir: Path, seconds: float) -> dict:
    from pendulab.backends.mujoco.render import render_video
    from pendulab.vision import track_video, write_tracks

    video = outdir / "rig.mp4"
    info = render_video(scenario, video, fps=30, size=(640, 480), seconds=seconds, markers=True)
    _say(f"video {video} ({info.get('frames')} frames)")
    calib = video.with_suffix(".calibration.toml")
    tracks = track_video(video, calibration=calib, l20=scenario.rig.l20)
    # ``outdir`` is the staging folder that is renamed afterwards: the files name the video
    # relative to the folder they lie in, not by the staging path that no longer exists
    tracks.attrs["video"] = video.name
    write_tracks(tracks, outdir / "tracks.nc")
    truth_csv = video.with_suffix(".truth.csv")
    summary: dict = {"video": video.name, "frames": info.get("frames")}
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
    from pendulab.validation.baselines import load_baselines
    from pendulab.validation.report import report_verdicts, run_settings, write_report
    from pendulab.validation.suite import run_validation
    from pendulab.validation.verdict import verdict_line

    name = f"{DEFAULT_SCENARIO}:quick" if quick else DEFAULT_SCENARIO
    sc = load_scenario(name)
    t_start = time.perf_counter()
    with staged_output(outdir, merge=True) as stage:
        _say(f"scenario {sc.full_name}: {sc.description}")
        # one set of runs for the overlay, the per-backend files and the report, so that
        # they cannot disagree on the settings
        _say("every backend against the reference, engines at their accurate options ...")
        results = run_validation([name], "all", {}, full=False, verbose=False)
        runs = write_backends(results, stage / "backends")
        settings = {b: run_settings(results, b).label for b in runs}
        overlay_plot(runs, stage / "engines_overlay.png", settings)
        summary = {"scenario": sc.full_name, "backends": {
            k: {"status": v.attrs["status"], "wall_time": v.attrs["wall_time"],
                "settings": settings[k]} for k, v in runs.items()}}
        summary["vision"] = video_round_trip(sc, stage, seconds=1.0 if quick else 3.0)
        baselines = load_baselines()
        write_report(results, stage / "report.html", baselines=baselines, views=True)
        verdicts = report_verdicts(results, baselines)
        summary["verdict"] = {b: v.status for b, v in verdicts.items()}
        (stage / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    _say(f"done in {time.perf_counter() - t_start:.0f} s: see {outdir}/report.html")
    print(verdict_line(verdicts), flush=True)
    return 0
