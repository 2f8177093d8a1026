"""Figure studies of the actuators (paper Figs. 5-7): plots and CSVs from a scenario."""

from __future__ import annotations

from pathlib import Path
from typing import Any

# ---------------------------------------------------------------------------------------------
# Fig. 5 and 6: the solenoid pair's force characteristic


def solenoid_force_study(scenario: Any, outdir: Path) -> list[Path]:
    """Figs. 5-6: force (N, positive upward) on the plunger M vs its position x (m) from the
    pair's centre, for the scenario's ``[coils]`` set and the families in ``study.options``:

    ``distances`` (m, coil centre distance d), ``magnet_outer_diameters`` (m), ``turns``,
    ``currents`` (A), ``x_range`` (m, [min, max]), ``points`` (default 481), ``compare_exact``
    (default true: the exact off-axis model dashed over the scenario's ``coils.model``).
    Missing families fall back to the scenario's own value.

    Writes ``<name>_distance.png`` (the pair per d, each curve classified SPF/QCF/DPF),
    ``<name>_single_coil.png`` (one coil: the OLF segment through 0 and the SPF lobe),
    ``<name>_magnet_diameter.png``, ``<name>_turns.png`` (pair at the scenario's d and a single
    coil), ``<name>_current.png`` (pair), ``<name>.csv`` (every curve, long format: panel,
    configuration, model, x in m, force in N) and ``<name>_summary.csv`` (shape class, F(0),
    extreme force and its position per curve). Returns the written paths.
    """
    import csv
    import dataclasses

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from pendulab.models.actuators.solenoid import (
        SingleCoil,
        SolenoidPair,
        classify_force_shape,
    )

    coils = scenario.coils
    study = getattr(scenario, "study", None)
    opts = dict(getattr(study, "options", {}) or {})
    distances = [float(v) for v in opts.get("distances", [coils.distance])]
    diameters = [float(v) for v in opts.get("magnet_outer_diameters",
                                            [coils.magnet.outer_diameter])]
    turns_list = [float(v) for v in opts.get("turns", [coils.coil.turns])]
    currents = [float(v) for v in opts.get("currents", [coils.current])]
    x_lo, x_hi = (float(v) for v in opts.get("x_range", [-0.12, 0.12]))
    x = np.linspace(x_lo, x_hi, int(opts.get("points", 481)))
    compare_exact = bool(opts.get("compare_exact", True)) and coils.model != "exact"
    model = coils.model

    def pair(**kw: Any) -> SolenoidPair:
        p = dict(coil=coils.coil, magnet=coils.magnet, distance=coils.distance,
                 current=coils.current, model=model, sign=coils.sign)
        p.update(kw)
        return SolenoidPair(**p)

    def single(**kw: Any) -> SingleCoil:
        p = dict(coil=coils.coil, magnet=coils.magnet, current=coils.current, model=model,
                 sign=coils.sign)
        p.update(kw)
        return SingleCoil(**p)

    curves: list[dict[str, Any]] = []

    def add(panel: str, label: str, actuator: Any, xs: Any = x, shape: bool = True) -> Any:
        F = actuator.static_force(xs)
        k = int(np.argmax(np.abs(F)))
        curves.append({"panel": panel, "configuration": label, "model": actuator.model,
                       "x": xs, "F": F, "shape": classify_force_shape(xs, F) if shape else "",
                       "F_center": float(actuator.static_force(0.0)),
                       "F_extreme": float(F[k]), "x_extreme": float(xs[k])})
        return F

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []

    def finish(fig: Any, axes: Any, stem: str, title: str) -> None:
        for ax in np.ravel(axes):
            ax.axhline(0.0, color="0.6", lw=0.6)
            ax.set_xlabel("x = yM - center (m, Y down)")
            ax.set_ylabel("F (N, upward)")
            ax.legend(fontsize=7)
            ax.grid(alpha=0.3)
        fig.suptitle(title, fontsize=9)
        fig.tight_layout()
        path = outdir / f"{scenario.name}_{stem}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)

    geo = (f"\ncoil Lc = {coils.coil.length * 1e3:g} mm, R1/R2 = {coils.coil.inner_radius * 1e3:g}/"
           f"{coils.coil.outer_radius * 1e3:g} mm, N = {coils.coil.turns:g}; magnet d1/d2 = "
           f"{coils.magnet.inner_diameter * 1e3:g}/{coils.magnet.outer_diameter * 1e3:g} mm, "
           f"l = {coils.magnet.length * 1e3:g} mm, Br = {coils.magnet.remanence:g} T")

    # Fig. 5a: the coil distance decides the shape (SPF -> QCF -> DPF as d grows)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, d in enumerate(distances):
        F = add("distance", f"d = {d * 1e3:g} mm", pair(distance=d))
        ax.plot(x, F, color=f"C{i}", label=f"d = {d * 1e3:g} mm: {curves[-1]['shape']}")
        if compare_exact:
            Fe = add("distance", f"d = {d * 1e3:g} mm", pair(distance=d, model="exact"))
            ax.plot(x, Fe, color=f"C{i}", ls="--", lw=0.9, label="  exact off-axis model")
    finish(fig, ax, "distance", f"pair, I = {coils.current:g} A, {model} model; {geo}")

    # Fig. 6: one coil gives an oblique linear segment through 0 and single-peak lobes
    fig, ax = plt.subplots(figsize=(7, 4.5))
    s = single()
    F = add("single_coil", "single coil", s)
    xp = abs(curves[-1]["x_extreme"])
    ax.plot(x, F, color="C0", label=f"single coil, I = {coils.current:g} A: "
                                    f"{curves[-1]['shape']}")
    seg = x[np.abs(x) <= 0.5 * xp]
    add("single_coil", "single coil |x| <= x_peak/2", s, seg)
    ax.plot(seg, s.static_force(seg), color="C1", lw=3, alpha=0.6,
            label=f"|x| <= {0.5 * xp * 1e3:.0f} mm: {curves[-1]['shape']}")
    # the lobe that pushes M upward (x > 0 for sign = +1: M below the coil is attracted up)
    lobe = x[x >= 0.0] if float(s.static_force(xp)) > 0 else x[x <= 0.0]
    add("single_coil", "single coil, one lobe", s, lobe)
    ax.plot(lobe, s.static_force(lobe), color="C2", lw=3, alpha=0.4,
            label=f"one lobe: {curves[-1]['shape']}")
    finish(fig, ax, "single_coil", f"single coil, {model} model; {geo}")

    # families: magnet outer diameter and turns, for the pair at the scenario's d and one coil
    for stem, values, fmt, make in (
        ("magnet_diameter", diameters, "d2 = {:g} mm",
         lambda v: {"magnet": dataclasses.replace(coils.magnet, outer_diameter=v)}),
        ("turns", turns_list, "N = {:g}",
         lambda v: {"coil": dataclasses.replace(coils.coil, turns=v)}),
    ):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
        for i, v in enumerate(values):
            label = fmt.format(v * 1e3 if stem == "magnet_diameter" else v)
            F = add(stem, f"pair, {label}", pair(**make(v)))
            axes[0].plot(x, F, color=f"C{i}", label=f"{label}: {curves[-1]['shape']}")
            F = add(stem, f"single coil, {label}", single(**make(v)))
            axes[1].plot(x, F, color=f"C{i}", label=label)
        axes[0].set_title(f"pair, d = {coils.distance * 1e3:g} mm", fontsize=8)
        axes[1].set_title("single coil", fontsize=8)
        finish(fig, axes, stem, f"I = {coils.current:g} A, {model} model; {geo}")

    # Fig. 5b: the force scales with the current
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, c in enumerate(currents):
        F = add("current", f"I = {c:g} A", pair(current=c))
        ax.plot(x, F, color=f"C{i}", label=f"I = {c:g} A")
    finish(fig, ax, "current", f"pair, d = {coils.distance * 1e3:g} mm, {model} model; {geo}")

    data_csv = outdir / f"{scenario.name}.csv"
    with data_csv.open("w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["panel", "configuration", "model", "x_m", "force_N"])
        for c in curves:
            for xi, fi in zip(c["x"], c["F"]):
                wr.writerow([c["panel"], c["configuration"], c["model"], f"{xi:.9g}",
                             f"{fi:.9g}"])
    summary_csv = outdir / f"{scenario.name}_summary.csv"
    keys = ["panel", "configuration", "model", "shape", "F_center", "F_extreme", "x_extreme"]
    with summary_csv.open("w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        wr.writeheader()
        wr.writerows(curves)
    return [*paths, data_csv, summary_csv]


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
