"""The report's bifurcation-agreement section: each engine's loss of stability and leading
multipliers of the Fig. 9 rig's period-1 orbit (:mod:`.continuation_agreement`) drawn over the
reference's continued branch, and a table of the numbers."""

from __future__ import annotations

import html
import math

import numpy as np
from matplotlib.figure import Figure

from pendulab.colors import backend_color, backend_style
from pendulab.validation.report_figures import png

__all__ = ["continuation_figure", "continuation_section"]


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _g(v: float, digits: int = 6) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}g}"


def continuation_figure(comparisons) -> bytes | None:
    """Top: the largest multiplier modulus against omega (reference branch, each engine's
    three orbits and its quadratic); bottom: l1 at phase 0 (m). None without comparisons."""
    if not comparisons:
        return None
    ref = comparisons[0].reference
    fig = Figure(figsize=(10, 6.2))
    ax, ax_l1 = fig.subplots(2, 1, sharex=True)
    style = backend_style("reference")
    ax.plot(ref.p, ref.rho, "-", label="reference branch", **style)
    ax_l1.plot(ref.p, ref.l1, "-", **style)
    if math.isfinite(ref.located):
        ax.axvline(ref.located, color="k", lw=0.8, ls=":",
                   label=f"reference loss of stability {ref.located:.6f}")
    for cc in comparisons:
        colour = backend_color(cc.backend)
        rho = np.abs(cc.multipliers).max(axis=1)
        ax.plot(cc.omegas, rho, "o", color=colour, mfc="none", ms=7,
                label=f"{cc.backend}: loss of stability {_g(cc.param, 7)}")
        ok = np.isfinite(rho)
        if ok.sum() == 3:
            x = np.linspace(cc.omegas[0], cc.omegas[-1], 60)
            ax.plot(x, np.polyval(np.polyfit(cc.omegas, rho, 2), x), "-", color=colour, lw=0.8)
        if math.isfinite(cc.param):
            ax.axvline(cc.param, color=colour, lw=0.8, ls="--")
        ax_l1.plot(cc.omegas, cc.orbits[:, 0], "o", color=colour, mfc="none", ms=7)
    ax.axhline(1.0, color="0.5", lw=0.6)
    ax.set_ylabel(r"largest $|\mu|$")
    ax.legend(fontsize=7, loc="best")
    ax.set_title("period-1 orbit of the Fig. 9 rig: engines (markers) on the reference branch")
    ax_l1.set_ylabel(r"$l_1$ at phase 0 [m]")
    ax_l1.set_xlabel(r"$\omega$ [rad/s]")
    fig.tight_layout()
    return png(fig)


def _mu_text(mu: np.ndarray) -> str:
    if not np.all(np.isfinite(mu)):
        return "-"
    m = mu[0]
    return f"{m.real:.5f} &plusmn; {abs(m.imag):.5f}i (|&mu;| {abs(m):.6f})"


def continuation_section(comparisons, img) -> str:
    """The section's HTML; ``img(png_bytes, alt)`` makes the image tag. Empty without
    comparisons."""
    if not comparisons:
        return ""
    ref = comparisons[0].reference
    omegas = comparisons[0].omegas
    head = ("<tr><th>backend</th><th>loss of stability<br><span class=note>rad/s</span></th>"
            "<th>bif_param_error<br><span class=note>rad/s</span></th>"
            "<th>bif_multiplier_error</th>"
            + "".join(f"<th>leading multiplier at &omega; = {w:g}</th>" for w in omegas)
            + "<th>runs</th><th>wall<br><span class=note>s</span></th><th>note</th></tr>")
    rows = [f"<tr><td>reference</td><td>{_g(ref.located, 8)} (branch), {_g(ref.cheap, 8)} "
            "(3 omegas)</td><td>-</td><td>-</td>"
            + "".join(f"<td>{_mu_text(m)}</td>" for m in ref.multipliers)
            + f"<td>-</td><td>{ref.wall_s:.1f}</td><td></td></tr>"]
    for cc in comparisons:
        m = cc.metrics()
        rows.append(f"<tr><td>{_e(cc.backend)}</td><td>{_g(cc.param, 8)}</td>"
                    f"<td>{_g(m['bif_param_error'], 3)}</td>"
                    f"<td>{_g(m['bif_multiplier_error'], 3)}</td>"
                    + "".join(f"<td>{_mu_text(mu)}</td>" for mu in cc.multipliers)
                    + f"<td>{cc.runs}</td><td>{cc.wall_s:.1f}</td><td>{_e(cc.note)}</td></tr>")
    return ("<h2>Bifurcation agreement</h2>"
            + img(continuation_figure(comparisons), "bifurcation agreement")
            + "<p class=note>The reference continues the period-1 orbit of "
            f"{_e(ref.scenario)} and locates its first loss of stability (a Neimark-Sacker "
            "point) by a test function; each engine solves its orbit at the three omegas "
            "(chord Newton from the reference's orbit) and takes its monodromy by forward "
            "differences at the step of its own noise; the loss of stability is where the "
            "quadratic through the three largest moduli crosses 1, located the same way for "
            "the reference in the gated error.</p>"
            + f"<table>{head}{''.join(rows)}</table>")
