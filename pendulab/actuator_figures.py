"""Figure studies of the actuators (paper Figs. 5-7): plots and CSVs from a scenario."""

from __future__ import annotations

from pathlib import Path
from typing import Any

# ---------------------------------------------------------------------------------------------
# Fig. 7: crank-slider kinematics


def crank_kinematics_study(scenario: Any, outdir: Path) -> list[Path]:
    """Fig. 7: servo angle alpha(t) and rod angle beta(t) for x2 = f0 sin(omega t + theta).

    ``scenario.study.options``: ``periods`` (default 3), ``samples`` (900) and ``geometry``, a
    list of tables with ``name`` and any of ``crank, rod, x0, y0, y2`` (m), ``f0`` (m),
    ``omega`` (rad/s), ``theta`` (rad), ``branch`` (+1 / -1) or ``alpha0`` (rad: take the branch
    whose alpha(0) is nearest); missing keys come from the scenario's excitation. Without a
    ``geometry`` list the scenario's own excitation is the one geometry.

    Writes ``<name>.png`` (per geometry: alpha(t) over the pi-shifted sine of the same mean and
    half range, the paper's comparison, and beta(t)), ``<name>.csv`` (t in s; x2 in m; alpha,
    beta in rad; alpha_dot in rad/s per geometry) and ``<name>_summary.csv`` (relative RMS of
    alpha from its best-fit sine per geometry). Returns the written paths.
    """
    import csv
    import math

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from pendulab.models.actuators.crank import CrankDrive, sine_deviation

    opts = dict(scenario.study.options)
    exc, ck = scenario.excitation, scenario.excitation.crank
    defaults = {"crank": ck.crank, "rod": ck.rod, "x0": ck.x0, "y0": ck.y0, "y2": ck.y2,
                "f0": exc.f0, "omega": exc.omega, "theta": exc.theta}
    geoms = list(opts.get("geometry", [{"name": scenario.name}]))
    periods = float(opts.get("periods", 3))
    n = int(opts.get("samples", 900))

    rows: list[dict[str, Any]] = []
    columns: dict[str, Any] = {}
    for g in geoms:
        p = {**defaults, **{k: v for k, v in g.items() if k in defaults}}
        name = str(g.get("name", f"geometry{len(rows)}"))
        kw = {k: float(v) for k, v in p.items()}
        branch = g.get("branch")
        if branch is None and "alpha0" in g:
            # alpha(0) picks the assembly: the branch whose angle at x2(0) is nearest alpha0
            x2_0 = kw["f0"] * math.sin(kw["theta"])
            best = None
            for b in (1, -1):
                al0 = float(CrankDrive(mode="slider_sine", branch=b, **kw).servo_angle(x2_0))
                gap = abs(math.remainder(al0 - float(g["alpha0"]), 2 * math.pi))
                if best is None or gap < best[0]:
                    best = (gap, b)
            branch = best[1]
        drive = CrankDrive(mode="slider_sine", branch=None if branch is None else int(branch),
                           **kw)
        # whole periods without the end point, so the best-fit sine is unbiased
        t = np.linspace(0.0, periods * 2 * math.pi / drive.omega, n, endpoint=False)
        x2 = drive.position(t)
        al, al_dot, _ = drive.servo_state(t)
        # beta = atan2(..., x1 - x2) sits near +-pi when the pin is on the -x side: unwrap it
        beta = np.unwrap(drive.rod_angle(al, x2))
        dev, coef = sine_deviation(t, al, drive.omega)
        rows.append({"name": name, "crank": drive.crank, "rod": drive.rod, "x0": drive.x0,
                     "y0": drive.y0, "y2": drive.y2, "f0": drive.f0, "omega": drive.omega,
                     "branch": drive.branch, "alpha_0": float(al[0]),
                     "alpha_amplitude": float(math.hypot(coef[1], coef[2])),
                     "relative_rms_from_sine": dev, "alpha_sin_coef": float(coef[1]),
                     "t": t, "alpha": al, "beta": beta})
        columns[f"x2_{name}"] = x2
        columns[f"alpha_{name}"] = al
        columns[f"beta_{name}"] = beta
        columns[f"alpha_dot_{name}"] = al_dot

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(rows), 2, figsize=(11, 2.8 * len(rows)), squeeze=False)
    for (ax_a, ax_b), r in zip(axes, rows):
        t, al, w = r["t"], r["alpha"], r["omega"]
        mid, half = 0.5 * (al.max() + al.min()), 0.5 * (al.max() - al.min())
        # the paper's background sine is pi-shifted because alpha falls as x2 rises; an
        # assembly where alpha rises with x2 gets the unshifted one, or the comparison is moot
        shifted = r["alpha_sin_coef"] < 0.0
        ax_a.plot(t, mid + half * np.sin(w * t + (math.pi if shifted else 0.0)), color="0.7",
                  lw=3, label="pi-shifted sine" if shifted else "sine")
        ax_a.plot(t, al, color="C0", label="alpha(t)")
        ax_a.set_ylabel("alpha (rad)")
        ax_a.set_title(f"{r['name']}: a = {r['crank']:g} m, b = {r['rod']:g} m, "
                       f"({r['x0']:g}, {r['y0']:g}) m, y2 = {r['y2']:.4g} m, f0 = {r['f0']:g} m"
                       f"; {100 * r['relative_rms_from_sine']:.1f} % from sine", fontsize=8)
        ax_a.legend(fontsize=7, loc="upper right")
        ax_b.plot(t, r["beta"], color="C2")
        ax_b.set_ylabel("beta (rad)")
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.tight_layout()
    png = outdir / f"{scenario.name}.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)

    data_csv = outdir / f"{scenario.name}.csv"
    names = ["t", *columns]
    table = np.column_stack([rows[0]["t"] if rows else np.zeros(0), *columns.values()])
    np.savetxt(data_csv, table, delimiter=",", header=",".join(names), comments="", fmt="%.12g")

    summary_csv = outdir / f"{scenario.name}_summary.csv"
    keys = ["name", "crank", "rod", "x0", "y0", "y2", "f0", "omega", "branch", "alpha_0",
            "alpha_amplitude", "relative_rms_from_sine"]
    with summary_csv.open("w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        wr.writeheader()
        wr.writerows(rows)
    return [png, data_csv, summary_csv]
