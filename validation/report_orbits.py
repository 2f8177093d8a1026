"""The orbit-diagram section of the validation report (:mod:`.report`): per engine, its
orbit diagram beside the reference's (recorded l1 at t0 + nT against omega, up pass as dots,
down pass as rings), the per-omega verdicts as a strip under both (a row per pass and the
omega's verdict over both), and the omegas where they disagree, in words.
"""

from __future__ import annotations

import html

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from pendulab.colors import backend_color
from pendulab.validation.bifurcation import PASSES, OrbitComparison, OrbitDiagram
from pendulab.validation.orbit_verdict import AGREE_DISTANCE, VERDICTS
from pendulab.validation.report_figures import png

__all__ = ["orbit_figure", "orbit_section", "VERDICT_COLORS"]

#: agree, chaotic-both, disagree
VERDICT_COLORS = ("#3a9d5d", "#5b8fd6", "#d64541")


def _is_itself(oc: OrbitComparison) -> bool:
    """The reference's diagram against itself (no test-only override): exactly zero."""
    return oc.backend == "reference" and oc.eng is oc.ref


def _draw_diagram(ax, od: OrbitDiagram, title: str) -> None:
    color = backend_color(od.backend)
    for k, p in enumerate(PASSES):
        xs = [np.full(l1.size, om) for om, l1 in zip(od.omegas, od.l1[k]) if l1 is not None]
        ys = [l1 for l1 in od.l1[k] if l1 is not None]
        if not xs:
            continue
        style = {"mfc": color, "mew": 0} if p == "up" else {"mfc": "none", "mew": 0.8}
        ax.plot(np.concatenate(xs), np.concatenate(ys), "o", ms=3.5 if p == "up" else 5,
                color=color, alpha=0.8, label=f"{p} pass", **style)
    gaps = [om for k in range(len(PASSES)) for om, pts in zip(od.omegas, od.points[k])
            if pts is None]
    for om in sorted(set(gaps)):
        ax.axvline(om, color="orange", lw=0.8, alpha=0.6)
    ax.set_title(title + ("; orange: a gap" if gaps else ""), fontsize=10)
    ax.set_ylabel("l1 at t0 + nT (m)")
    ax.grid(alpha=0.25)
    ax.legend(fontsize=7)


def orbit_figure(oc: OrbitComparison) -> bytes:
    """The engine's diagram beside the reference's, and the verdict strip under both."""
    assert oc.ref is not None and oc.eng is not None
    fig = Figure(figsize=(14, 6.0), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=(4, 1))
    a_ref = fig.add_subplot(grid[0, 0])
    a_eng = fig.add_subplot(grid[0, 1], sharex=a_ref, sharey=a_ref)
    strip = fig.add_subplot(grid[1, :])
    st = oc.settings
    _draw_diagram(a_ref, oc.ref, f"reference ({st.periods} periods, the last {st.record} "
                                 "recorded)")
    _draw_diagram(a_eng, oc.eng, f"{oc.backend}")
    rows = [*(list(oc.verdicts[k]) for k in range(len(PASSES))), list(oc.omega_verdicts)]
    codes = np.array([[VERDICTS.index(v) for v in row] for row in rows], dtype=float)
    half = 0.5 * (oc.omegas[1] - oc.omegas[0]) if oc.omegas.size > 1 else 0.05
    strip.imshow(codes, aspect="auto", interpolation="nearest", vmin=0, vmax=2,
                 cmap=ListedColormap(VERDICT_COLORS),
                 extent=(oc.omegas[0] - half, oc.omegas[-1] + half, len(rows) - 0.5, -0.5))
    strip.set_yticks(range(len(rows)), [*PASSES, "omega"], fontsize=8)
    strip.set_xlim(a_ref.get_xlim())
    strip.set_xlabel("omega (rad/s)")
    strip.set_title("verdict per omega: " + ", ".join(
        f"{v} ({c})" for v, c in zip(VERDICTS, ("green", "blue", "red"))), fontsize=9)
    return png(fig)


def _note(oc: OrbitComparison) -> str:
    m = oc.metrics()
    counts = {v: int(np.count_nonzero(oc.omega_verdicts == v)) for v in VERDICTS}
    bad = oc.disagreeing_omegas()
    where = ("disagree at omega = " + ", ".join(f"{w:.3f}" for w in bad) + " rad/s"
             if bad.size else "no omega disagrees")
    e = html.escape
    return (f"<p class=note>{e(oc.backend)} ({e(oc.settings.name)} preset, "
            f"{oc.omegas.size} omegas x 2 passes): agree {counts['agree']}, chaotic on both "
            f"sides with matching l1 statistics {counts['chaotic-both']}, disagree "
            f"{counts['disagree']}; {e(where)}. Agreement: the same period and a mean set "
            f"distance of the recorded positions of m1 and m2 at most {AGREE_DISTANCE:g} m "
            f"(median here {e(_num(m['orbit_distance_median']))} m, largest "
            f"{e(_num(m['orbit_distance_max']))} m). Run time of the engine's points "
            f"{oc.wall_eng:.1f} s, the reference's {oc.wall_ref:.1f} s.</p>")


def _num(v: float) -> str:
    return "-" if not np.isfinite(v) else f"{v:.3g}"


def orbit_section(orbits: list[OrbitComparison], img) -> str:
    """The section's HTML ("" without an engine comparison); ``img(png_bytes, alt)`` makes
    the page's inline image."""
    shown = [oc for oc in orbits if not _is_itself(oc)]
    if not shown:
        return ""
    parts = ["<h2>Orbit diagrams</h2>"]
    for oc in shown:
        parts.append(img(orbit_figure(oc), f"orbit diagram {oc.backend}"))
        parts.append(_note(oc))
    return "\n".join(parts)
