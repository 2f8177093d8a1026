"""Plots of Trajectories (matplotlib, Agg): the paper's Fig. 12-style time histories and phase
planes, drawn in the backend's colour (:mod:`pendulab.colors`). Every function returns the PNG
paths it wrote."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pendulab.colors import backend_color  # noqa: E402

LABELS = {
    "phi1": r"$\varphi_1$ [rad]", "phi2": r"$\varphi_2$ [rad]", "X0": r"$X_0$ [m]",
    "l1": r"$l_1$ [m]", "l2": r"$l_2$ [m]", "l1_dot": r"$\dot l_1$ [m/s]",
    "phi1_dot": r"$\dot\varphi_1$ [rad/s]", "tension": r"$T_0$ [N]", "energy": "E [J]",
}


def _title(ds) -> str:
    return (f"{ds.attrs.get('scenario', '')} on {ds.attrs.get('backend', '')} "
            f"({ds.attrs.get('status', '')})")


def time_histories(ds, path: Path, variables=("phi1", "phi2", "X0", "l1", "l2")) -> Path:
    """Stacked time histories as in the paper's Fig. 12."""
    variables = [v for v in variables if v in ds]
    fig, axes = plt.subplots(len(variables), 1, sharex=True, figsize=(8, 1.7 * len(variables)))
    axes = np.atleast_1d(axes)
    t = ds["time"].values
    color = backend_color(str(ds.attrs.get("backend", "")))
    for ax, v in zip(axes, variables):
        ax.plot(t, ds[v].values, lw=0.8, color=color)
        ax.set_ylabel(LABELS.get(v, v))
        ax.grid(alpha=0.3)
    if "slack" in ds and bool(ds["slack"].any()):
        for ax in axes:
            ax.fill_between(t, 0, 1, where=ds["slack"].values, transform=ax.get_xaxis_transform(),
                            color="0.5", alpha=0.18, lw=0, label="cable slack / T0 < 0")
        axes[0].legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(_title(ds), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def phase_planes(ds, path: Path) -> Path:
    """(phi1, phi1') and (l1, l1') phase planes."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    color = backend_color(str(ds.attrs.get("backend", "")))
    for ax, (x, v) in zip(axes, (("phi1", "phi1_dot"), ("l1", "l1_dot"))):
        ax.plot(ds[x].values, ds[v].values, lw=0.5, color=color)
        ax.set_xlabel(LABELS[x])
        ax.set_ylabel(LABELS[v])
        ax.grid(alpha=0.3)
    fig.suptitle(_title(ds), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def trajectory_plots(ds, outdir: Path) -> list[Path]:
    outdir = Path(outdir)
    return [time_histories(ds, outdir / "time_histories.png"),
            phase_planes(ds, outdir / "phase_planes.png")]


def family_plot(runs: list[tuple[str, object]], variable: str, path: Path, title: str,
                mark_stick: bool = True, exact_stick: list[bool] | None = None) -> Path:
    """One variable of several runs overlaid (e.g. l1(t) for three friction coefficients);
    stretches where |l1'| < 1e-3 m/s for at least 0.05 s are marked as stick phases. Runs
    flagged in ``exact_stick`` (the exact stick-slip model, which holds l1' at exactly 0 while
    O2 sticks) get their exact stick intervals marked instead, however short."""
    fig, ax = plt.subplots(figsize=(8, 4))
    exact_stick = exact_stick or [False] * len(runs)
    n_marked = 0
    for (label, ds), exact in zip(runs, exact_stick):
        t = ds["time"].values
        line, = ax.plot(t, ds[variable].values, lw=0.8, label=label)
        if mark_stick and variable == "l1" and "l1_dot" in ds:
            spans = stick_phases(t, ds["l1_dot"].values, exact=exact)
            for a, b in spans:
                ax.axvspan(t[a], t[b], color=line.get_color(), alpha=0.25, lw=0)
                ax.plot(t[a:b + 1], ds[variable].values[a:b + 1], lw=2.5,
                        color=line.get_color(), solid_capstyle="butt")
            n_marked += len(spans)
    if mark_stick and variable == "l1":
        ax.text(0.01, 0.01, f"stick phases marked (shaded): {n_marked}", transform=ax.transAxes,
                fontsize=7, va="bottom")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(LABELS.get(variable, variable))
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def stick_phases(t: np.ndarray, v: np.ndarray, vtol: float = 1e-3,
                 min_duration: float = 0.05, exact: bool = False) -> list[tuple[int, int]]:
    """Index ranges where |v| < vtol (m/s) for at least ``min_duration`` (s); with ``exact``,
    every range of at least two samples where v is exactly 0 (the stick-slip model's stick of
    O2; a single exact zero is only a crossing), of any duration."""
    slow = (np.asarray(v) == 0.0) if exact else np.abs(v) < vtol
    if exact:
        min_duration = 1e-300
    out = []
    i = 0
    n = len(v)
    while i < n:
        if slow[i]:
            j = i
            while j + 1 < n and slow[j + 1]:
                j += 1
            if t[j] - t[i] >= min_duration:
                out.append((i, j))
            i = j + 1
        else:
            i += 1
    return out
