"""Figures of the dynamics analyses (matplotlib, Agg): Fig. 9-style orbit diagrams, parameter
maps, Poincare sections and phase planes (Figs. 10-11), running Lyapunov estimates.

Every function takes data (an xarray Dataset from :func:`.sweep.collect` or arrays) and a
path, draws on its own figure and returns the path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .poincare import phase_plane_plot, poincare_plot

__all__ = ["orbit_diagram_plot", "parameter_map_plot", "section_figure", "lyapunov_plot"]


def _figure(*args: Any, **kw: Any):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kw)


def _save(fig, path: str | Path) -> Path:
    import matplotlib.pyplot as plt

    path = Path(path)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return path


def orbit_diagram_plot(ds, path: str | Path, *, param: str, title: str = "") -> Path:
    """Stroboscopic l1 dots over the swept parameter, lambda1 on a second axis (Fig. 9).

    Up and down continuation passes (``chain`` coordinate) get their own colours; gaps (an l1
    bound ended the run) are marked with a cross at the top; exponents flagged as not
    converged (they moved by more than their error under the convergence check) are drawn as
    open red markers, converged ones as filled dots with error bars.
    """
    fig, ax = _figure(figsize=(10, 5))
    x = np.asarray(ds[param].values, float)
    l1 = np.asarray(ds["l1"].values, float)
    chains = np.asarray(ds["chain"].values)
    colours = ["k", "C0", "C2", "C4", "C5", "C6"]
    n_chains = np.unique(chains).size  # e.g. the up and down continuation passes
    for j, c in enumerate(np.unique(chains)):
        sel = chains == c
        xs = np.repeat(x[sel], l1.shape[1])
        ax.plot(xs, l1[sel].ravel(), ".", ms=0.8, mew=0, color=colours[j % len(colours)],
                alpha=0.6, rasterized=True, label=f"chain {c}" if n_chains <= 4 else None)
    gap = np.asarray(ds["gap"].values, bool) if "gap" in ds else np.zeros(x.size, bool)
    if gap.any():
        top = np.nanmax(l1) if np.isfinite(l1).any() else 1.0
        ax.plot(x[gap], np.full(gap.sum(), top), "x", color="C3", ms=4,
                label="gap (l1 bound reached)")
    ax.set_xlabel(param)
    ax.set_ylabel(r"$l_1(t_0 + nT)$ [m]")
    if "lyapunov" in ds:
        ax2 = ax.twinx()
        lam = np.asarray(ds["lyapunov"].values, float)[:, 0]
        err = np.asarray(ds["lyapunov_error"].values, float)[:, 0]
        flag = np.asarray(ds["lyapunov_flagged"].values)[:, 0].astype(bool)
        ok = ~flag & np.isfinite(lam)
        bad = flag & np.isfinite(lam)
        ax2.errorbar(x[ok], lam[ok], yerr=err[ok], fmt="o", ms=2.5, color="C1", lw=0.6,
                     label=r"$\lambda_1$ (converged)")
        ax2.plot(x[bad], lam[bad], "o", ms=3.5, mfc="none", color="C3",
                 label=r"$\lambda_1$ flagged (moved more than its error)")
        ax2.axhline(0.0, color="C1", lw=0.5, ls=":")
        ax2.set_ylabel(r"$\lambda_1$ [1/s]", color="C1")
        ax2.legend(loc="upper left", fontsize=7)
    ax.legend(loc="lower left", fontsize=7, markerscale=8)
    ax.set_title(title or "orbit diagram (stroboscopic)")
    return _save(fig, path)


def parameter_map_plot(ds, path: str | Path, *, param: str, param2: str,
                       title: str = "") -> Path:
    """Two-parameter maps as images: lambda1 (if computed) and the detected period."""
    x = np.asarray(ds[param].values, float)
    y = np.asarray(ds[param2].values, float)
    xs, ys = np.unique(x), np.unique(y)
    panels = [("period", "detected period (0: none, -1: gap)")]
    if "lyapunov" in ds:
        panels.insert(0, ("lyapunov", r"$\lambda_1$ [1/s]"))
    fig, axes = _figure(1, len(panels), figsize=(5.5 * len(panels), 4.5), squeeze=False)
    for ax, (name, label) in zip(axes[0], panels):
        vals = np.asarray(ds[name].values, float)
        if vals.ndim > 1:
            vals = vals[:, 0]
        img = np.full((ys.size, xs.size), np.nan)
        img[np.searchsorted(ys, y), np.searchsorted(xs, x)] = vals
        extent = (xs[0], xs[-1], ys[0], ys[-1])
        cmap = "coolwarm" if name == "lyapunov" else "viridis"
        kw: dict[str, Any] = {}
        if name == "lyapunov" and np.isfinite(img).any():
            v = float(np.nanmax(np.abs(img)))
            kw = {"vmin": -v, "vmax": v}
        im = ax.imshow(img, origin="lower", aspect="auto", extent=extent, cmap=cmap,
                       interpolation="nearest", **kw)
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xlabel(param)
        ax.set_ylabel(param2)
    fig.suptitle(title or "two-parameter map")
    return _save(fig, path)


def section_figure(points: np.ndarray, orbit: np.ndarray, path: str | Path, *,
                   title: str = "", section_label: str = "section") -> Path:
    """Poincare points in (phi1, phi1') and (l1, l1') with the phase plane (l1, l1') (Figs.
    10-11). ``points`` and ``orbit`` are 8-D states, shapes (m, 8) and (q, 8)."""
    fig, axes = _figure(1, 3, figsize=(15, 4.5))
    if points.shape[0]:
        poincare_plot(axes[0], points[:, [2, 6]], xlabel=r"$\varphi_1$ [rad]",
                      ylabel=r"$\dot\varphi_1$ [rad/s]", s=2.0)
        poincare_plot(axes[1], points[:, [0, 4]], s=2.0)
    axes[0].set_title(f"{section_label}: " + r"$(\varphi_1, \dot\varphi_1)$")
    axes[1].set_title(f"{section_label}: " + r"$(l_1, \dot l_1)$")
    if orbit.shape[0]:
        phase_plane_plot(axes[2], orbit[:, 0], orbit[:, 4], linewidth=0.2)
    axes[2].set_title("phase plane")
    fig.suptitle(title)
    return _save(fig, path)


def lyapunov_plot(times: np.ndarray, running: np.ndarray, path: str | Path, *,
                  exponents: np.ndarray, error: np.ndarray, flagged: np.ndarray,
                  title: str = "") -> Path:
    """Running estimates of every exponent over the averaging time; flagged ones dashed."""
    fig, ax = _figure(figsize=(8, 5))
    for i in range(running.shape[1]):
        ls = "--" if flagged[i] else "-"
        ax.plot(times, running[:, i], ls, lw=0.8,
                label=rf"$\lambda_{i + 1}$ = {exponents[i]:+.4f} $\pm$ {error[i]:.4f}"
                + (" (flagged)" if flagged[i] else ""))
    ax.set_xscale("log")
    ax.set_xlabel("averaging time [s]")
    ax.set_ylabel("running estimate [1/s]")
    ax.legend(fontsize=7)
    ax.set_title(title)
    return _save(fig, path)
