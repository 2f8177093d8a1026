"""The figures of the validation report, each returned as PNG bytes (matplotlib, Agg).

Every backend is drawn in its one colour (:func:`pendulab.colors.backend_color`); the
reference is the wide translucent black line underneath. A figure that would have nothing to
show returns None, so that the page leaves its section out.
"""

from __future__ import annotations

import io
import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from pendulab.colors import backend_color, backend_style

__all__ = ["png", "overlay", "error_curves", "convergence", "speed_accuracy"]

DPI = 90  # px per inch: the figures are sized in inches for a page about 1300 px wide


def png(fig: Figure) -> bytes:
    """The figure as PNG bytes."""
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def _engines(sr, backends: list[str]):
    """(backend, run) of the runs with a trajectory that are not the truth itself."""
    for b in backends:
        run = sr.runs.get(b)
        if run is None or run.traj is None:
            continue
        if b == "reference" and run.metrics.get("pos_max_run", math.nan) == 0.0:
            continue  # the reference against itself: identical to the truth line
        yield b, run


def overlay(sr, backends: list[str], settings_label: str) -> bytes:
    """Time histories of l1, phi1, phi2, yM: the reference and every engine."""
    variables = ("l1", "phi1", "phi2", "yM")
    fig = Figure(figsize=(14, 5.2), layout="constrained")
    axes = fig.subplots(len(variables), 1, sharex=True)
    for ax, v in zip(axes, variables):
        ax.plot(sr.ref.time, sr.ref[v], label="reference", **backend_style("reference"))
        for b, run in _engines(sr, backends):
            ax.plot(run.traj.time, run.traj[v], label=b, **backend_style(b))
        if sr.horizon.t_end < float(sr.ref.time[-1]):
            ax.axvline(sr.horizon.t_end, color="gray", ls=":", lw=1)
        ax.set_ylabel(f"{v} ({sr.ref[v].attrs.get('units', '')})")
        ax.grid(alpha=0.25)
    axes[0].set_title(f"{sr.name}: time histories ({settings_label})", fontsize=10, loc="left")
    # above the axes, right of the title: inside, it would cover the lines wherever they run
    axes[0].legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8, ncol=6,
                   frameon=False, borderaxespad=0.1)
    axes[-1].set_xlabel("t (s)")
    return png(fig)


def error_curves(sr, backends: list[str], threshold: float) -> bytes | None:
    """Largest body position error against time, per engine, with the 1 mm threshold."""
    from pendulab.validation.metrics import error_in_time

    fig = Figure(figsize=(14, 3.4), layout="constrained")
    ax = fig.subplots()
    drawn = 0
    for b, run in _engines(sr, backends):
        t, e = error_in_time(run.traj, sr.ref)
        e = np.where(e > 0, e, np.nan)  # log axis: an exact zero has no place on it
        if np.any(np.isfinite(e)):
            ax.semilogy(t, e, color=backend_color(b), lw=1, label=b)
            drawn += 1
    if not drawn:
        return None
    ax.axhline(threshold, color="gray", ls="--", lw=1, label=f"{threshold:g} m")
    if sr.horizon.t_end < float(sr.ref.time[-1]):
        ax.axvline(sr.horizon.t_end, color="gray", ls=":", lw=1, label="horizon")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("position error (m)")
    ax.set_title(f"{sr.name}: largest position error of M, m1, m2", fontsize=10)
    ax.grid(alpha=0.25, which="both")
    ax.legend(fontsize=8, ncol=6, loc="lower right")
    return png(fig)


def convergence(studies) -> bytes | None:
    """Error against the refinement knob per study, with the fitted order and the floor."""
    studies = [s for s in studies if s.points]
    if not studies:
        return None
    fig = Figure(figsize=(min(14, 3.6 * len(studies)), 3.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(studies)))
    for ax, st in zip(axes, studies):
        h = np.array([p.value for p in st.points])
        e = np.array([p.error for p in st.points])
        ok = np.isfinite(e) & (e > 0)
        c = backend_color(st.backend)
        ax.loglog(h[ok], e[ok], "o-", color=c)
        if np.isfinite(st.order) and ok.any():
            h0, e0 = h[ok][0], e[ok][0]
            ax.loglog(h[ok], e0 * (h[ok] / h0) ** st.order, ":", color="gray",
                      label=f"order {st.order:.2f}")
            ax.legend(fontsize=8)
        if np.isfinite(st.floor):
            ax.axhline(st.floor, color=c, ls="--", lw=0.7)
        ax.xaxis.set_minor_formatter(NullFormatter())  # 3x10^-4 labels collide on a decade
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(st.key.split(".")[-1])
        ax.set_ylabel("position error (m)")
        ax.set_title(st.backend, fontsize=10, color=c)
        ax.grid(alpha=0.25, which="both")
    return png(fig)


def speed_accuracy(res) -> bytes | None:
    """Position error against wall time: refinement studies (lines) and scenario runs."""
    fig = Figure(figsize=(8, 4.6), layout="constrained")
    ax = fig.subplots()
    drawn = False
    for b in res.backends:
        c = backend_color(b)
        for st in res.convergence:
            pts = [(p.wall_time, p.error) for p in st.points
                   if st.backend == b and math.isfinite(p.error) and p.error > 0]
            if pts:
                x, y = zip(*pts)
                ax.loglog(x, y, "o-", color=c, label=f"{b}: refinement ({st.scenario})")
                drawn = True
        pts = [(run.metrics.get("wall_time", math.nan), run.metrics.get("pos_max", math.nan))
               for sr in res.scenarios for bb, run in sr.runs.items() if bb == b]
        pts = [(x, y) for x, y in pts if math.isfinite(x) and x > 0 and math.isfinite(y)
               and y > 0]
        if pts:
            x, y = zip(*pts)
            ax.loglog(x, y, "s", mfc="none", color=c, label=f"{b}: scenario runs")
            drawn = True
    if not drawn:
        return None
    ax.set_xlabel("wall time of the run (s)")
    ax.set_ylabel("position error (m)")
    ax.grid(alpha=0.25, which="both")
    ax.legend(fontsize=7)
    return png(fig)
