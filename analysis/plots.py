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

__all__ = ["axis_label", "chain_labels", "converged_range", "lyapunov_figure", "lyapunov_plot",
           "orbit_diagram_figure", "orbit_diagram_plot", "parameter_map_plot",
           "poincare_figure", "point_style", "section_figure"]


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


def axis_label(coord) -> str:
    """``long_name [units]`` of a coordinate (its name where it has no long_name)."""
    name = coord.attrs.get("long_name", str(coord.name))
    units = coord.attrs.get("units")
    return f"{name} [{units}]" if units else name


def point_style(n: int) -> tuple[float, float]:
    """Marker size (pt) and alpha of an orbit diagram of ``n`` points: 3 pt, nearly opaque
    dots for a few thousand points; at 2 million (about 4 points per pixel of the panel)
    0.75 pt at alpha 0.1, so that a chaotic band reads as a density (grey where points are
    sparse, dark where they pile up), not a solid block, and isolated periodic points stay
    visible."""
    n = max(int(n), 1)
    size = float(np.clip(3.0 * (2.0e4 / n) ** 0.3, 0.5, 3.0))
    alpha = float(np.clip((2.0e4 / n) ** 0.5, 0.05, 0.9))
    return size, alpha


def chain_labels(ds, x: np.ndarray) -> dict[int, str]:
    """A name per continuation chain: "up pass" / "down pass" (the parameter rising or
    falling along the chain's steps), "fresh start at each value" for one-point chains."""
    chains = np.asarray(ds["chain"].values)
    steps = np.asarray(ds["step"].values) if "step" in ds else np.arange(chains.size)
    out: dict[int, str] = {}
    for c in np.unique(chains):
        sel = chains == c
        order = np.argsort(steps[sel])
        xs = x[sel][order]
        if xs.size < 2:
            out[int(c)] = "fresh start at each value"
        else:
            out[int(c)] = "up pass" if xs[-1] > xs[0] else "down pass"
    names = list(out.values())
    for c, name in out.items():  # two chains of one kind (several up passes): numbered
        if names.count(name) > 1 and name != "fresh start at each value":
            out[c] = f"{name} (chain {c})"
    return out


PASS_COLOURS = {"up pass": "C0", "down pass": "C3", "fresh start at each value": "k"}


def orbit_diagram_plot(ds, path: str | Path, *, param: str, title: str = "") -> Path:
    """:func:`orbit_diagram_figure` saved to ``path``."""
    return _save(orbit_diagram_figure(ds, param=param, title=title), path)


def orbit_diagram_figure(ds, *, param: str, title: str = ""):
    """Stroboscopic l1 over the swept parameter (Fig. 9), with the largest Lyapunov exponent
    in its own panel below (shared x axis) when the sweep computed it.

    The x axis is the parameter coordinate's long name and units (``rad/s`` for
    ``excitation.omega``); up and down continuation passes are named and coloured apart;
    points are sized and thinned for their number (:func:`point_style`), so 2 million read
    as a diagram, not a blot. Gaps (an l1 bound ended the run) are crosses at the top;
    exponents flagged as not converged are open red circles, the others dots with error
    bars.
    """
    from matplotlib.lines import Line2D

    from pendulab.netcdf_meta import key_coordinate

    coord = key_coordinate(ds, param)
    x = np.asarray(coord.values, float)
    l1 = np.asarray(ds["l1"].values, float)
    has_lyap = "lyapunov" in ds
    if has_lyap:
        fig, (ax, ax_l) = _figure(2, 1, figsize=(9, 6.5), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1.2], "hspace": 0.08})
    else:
        fig, ax = _figure(figsize=(9, 5))
    size, alpha = point_style(int(np.isfinite(l1).sum()))
    labels = chain_labels(ds, x)
    chains = np.asarray(ds["chain"].values)
    handles = []
    for name in dict.fromkeys(labels.values()):
        sel = np.isin(chains, [c for c, n in labels.items() if n == name])
        colour = PASS_COLOURS.get(name.split(" (")[0], "C2")
        ax.plot(np.repeat(x[sel], l1.shape[1]), l1[sel].ravel(), "o", ms=size, mew=0,
                color=colour, alpha=alpha, rasterized=True)
        # the legend's marker opaque and large: the plotted ones are thinned for density
        handles.append(Line2D([], [], ls="", marker="o", ms=5, color=colour, label=name))
    gap = np.asarray(ds["gap"].values, bool) if "gap" in ds else np.zeros(x.size, bool)
    if gap.any():
        top = np.nanmax(l1) if np.isfinite(l1).any() else 1.0
        handles.append(ax.plot(x[gap], np.full(gap.sum(), top), "x", color="C1", ms=4,
                               label="gap (l1 bound reached)")[0])
    ax.set_ylabel(r"$l_1(t_0 + nT)$ [m]")
    # beside the panel: "best" searched the million plotted points for a free corner (about
    # 0.9 s of a 250-omega diagram) and a chaotic band leaves none
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              framealpha=0.9, borderaxespad=0.0)
    ax.set_title(title or "orbit diagram (stroboscopic)")
    if has_lyap:
        lam = np.asarray(ds["lyapunov"].values, float)[:, 0]
        err = np.asarray(ds["lyapunov_error"].values, float)[:, 0]
        flag = np.asarray(ds["lyapunov_flagged"].values)[:, 0].astype(bool)
        ok = ~flag & np.isfinite(lam)
        bad = flag & np.isfinite(lam)
        ms = float(np.clip(2.5 * (250.0 / max(x.size, 1)) ** 0.5, 0.8, 2.5))
        ax_l.errorbar(x[ok], lam[ok], yerr=err[ok], fmt="o", ms=ms, color="k",
                      elinewidth=0.4 if x.size > 300 else 0.6, lw=0,
                      label=r"$\lambda_1$ (converged)")
        ax_l.plot(x[bad], lam[bad], "o", ms=ms + 1.0, mfc="none", color="C3", mew=0.8,
                  label=r"$\lambda_1$ flagged (moved more than its error)")
        ax_l.axhline(0.0, color="0.5", lw=0.6, ls=":")
        ax_l.set_ylabel(r"$\lambda_1$ [1/s]")
        ax_l.legend(loc="best", fontsize=7, framealpha=0.9)
        ax_l.set_xlabel(axis_label(coord))
    else:
        ax.set_xlabel(axis_label(coord))
    return fig


def parameter_map_plot(ds, path: str | Path, *, param: str, param2: str,
                       title: str = "") -> Path:
    """Two-parameter maps as images: lambda1 (if computed) and the detected period."""
    from pendulab.netcdf_meta import key_coordinate

    cx, cy = key_coordinate(ds, param), key_coordinate(ds, param2)
    x = np.asarray(cx.values, float)
    y = np.asarray(cy.values, float)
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
        ax.set_xlabel(axis_label(cx))
        ax.set_ylabel(axis_label(cy))
    fig.suptitle(title or "two-parameter map")
    return _save(fig, path)


def section_figure(points: np.ndarray, orbit: np.ndarray, path: str | Path, *,
                   title: str = "", section_label: str = "section") -> Path:
    """:func:`poincare_figure` saved to ``path``."""
    return _save(poincare_figure(points, orbit, title=title, section_label=section_label),
                 path)


def poincare_figure(points: np.ndarray, orbit: np.ndarray, *, title: str = "",
                    section_label: str = "section"):
    """Poincare points in (phi1, phi1') and (l1, l1') with the phase plane (l1, l1') (Figs.
    10-11). ``points`` and ``orbit`` are 8-D states, shapes (m, 8) and (q, 8).

    The points are sized for their number (4 pt for a few hundred down to 1 pt for 100 000)
    so a section reads at every length; the panels are laid out by matplotlib's constrained
    layout, so long tick labels and the title do not run into each other."""
    fig, axes = _figure(1, 3, figsize=(15, 4.8), layout="constrained")
    m = points.shape[0]
    size = float(np.clip(4.0 * (300.0 / max(m, 1)) ** 0.5, 0.6, 4.0))  # area in pt^2
    if m:
        poincare_plot(axes[0], points[:, [2, 6]], xlabel=r"$\varphi_1$ [rad]",
                      ylabel=r"$\dot\varphi_1$ [rad/s]", s=size)
        poincare_plot(axes[1], points[:, [0, 4]], s=size)
    axes[0].set_title(f"{section_label}: " + r"$(\varphi_1, \dot\varphi_1)$")
    axes[1].set_title(f"{section_label}: " + r"$(l_1, \dot l_1)$")
    if orbit.shape[0]:
        phase_plane_plot(axes[2], orbit[:, 0], orbit[:, 4], linewidth=0.3)
    axes[2].set_title(r"phase plane $(l_1, \dot l_1)$")
    for ax in axes:
        ax.ticklabel_format(useOffset=False)  # no "+8.1e-1" offset text over the labels
        ax.tick_params(labelsize=8)
    fig.suptitle(title, fontsize=10, wrap=True)
    return fig


def converged_range(times: np.ndarray, running: np.ndarray, exponents: np.ndarray,
                    error: np.ndarray) -> tuple[float, float]:
    """The y range (1/s) of a running-estimate plot: the running estimates over the second
    half of the averaging time (where they have settled) and the final exponents with their
    errors, padded by a quarter of the span. The first instants, where an estimate swings by
    orders of magnitude, do not set it."""
    t = np.asarray(times, float)
    late = t >= t[0] + 0.5 * (t[-1] - t[0]) if t.size else np.zeros(0, bool)
    vals = [np.asarray(running, float)[late].ravel(), np.asarray(exponents) - error,
            np.asarray(exponents) + error]
    v = np.concatenate(vals)
    v = v[np.isfinite(v)]
    if not v.size:
        return -1.0, 1.0
    lo, hi = float(v.min()), float(v.max())
    pad = 0.25 * max(hi - lo, 1e-3 * max(abs(lo), abs(hi)), 1e-6)
    return lo - pad, hi + pad


def lyapunov_plot(times: np.ndarray, running: np.ndarray, path: str | Path, *,
                  exponents: np.ndarray, error: np.ndarray, flagged: np.ndarray,
                  title: str = "") -> Path:
    """:func:`lyapunov_figure` saved to ``path``."""
    return _save(lyapunov_figure(times, running, exponents=exponents, error=error,
                                 flagged=flagged, title=title), path)


def lyapunov_figure(times: np.ndarray, running: np.ndarray, *, exponents: np.ndarray,
                    error: np.ndarray, flagged: np.ndarray, title: str = ""):
    """Running estimates of every exponent over the averaging time; flagged ones dashed; the
    y range from the settled part (:func:`converged_range`), the final value +- error shaded
    at the right."""
    fig, ax = _figure(figsize=(8, 5), layout="constrained")
    t = np.asarray(times, float)
    for i in range(running.shape[1]):
        ls = "--" if flagged[i] else "-"
        (line,) = ax.plot(t, running[:, i], ls, lw=0.9,
                          label=rf"$\lambda_{i + 1}$ = {exponents[i]:+.4f} $\pm$ "
                                rf"{error[i]:.4f} 1/s" + (" (flagged)" if flagged[i] else ""))
        if t.size:
            ax.axhspan(exponents[i] - error[i], exponents[i] + error[i],
                       xmin=0.9, xmax=1.0, color=line.get_color(), alpha=0.25, lw=0)
    ax.set_ylim(*converged_range(t, running, exponents, error))
    ax.set_xscale("log")
    ax.set_xlabel("averaging time [s]")
    ax.set_ylabel("running estimate [1/s]")
    ax.axhline(0.0, color="0.5", lw=0.5, ls=":")
    ax.legend(fontsize=7, loc="best", ncol=2 if running.shape[1] > 4 else 1)
    ax.set_title(title, fontsize=9, wrap=True)
    return fig
