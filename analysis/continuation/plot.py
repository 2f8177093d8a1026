"""The continuation figure: the branch's l1 at phase 0 over the parameter (stable solid,
unstable dashed, bifurcations marked) over an optional brute-force orbit diagram, and the
moduli of the multipliers against the parameter."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pendulab.netcdf_meta import coordinate_name, key_coordinate  # noqa: E402

from .arclength import Branch  # noqa: E402

__all__ = ["branch_plot"]

MARKERS = {"fold": ("s", "C3"), "period_doubling": ("D", "C1"), "neimark_sacker": ("o", "C2")}


def _runs(mask: np.ndarray) -> list[slice]:
    """Maximal runs of equal values of ``mask`` as slices overlapping by one point, so that
    the solid and dashed pieces of a line join."""
    edges = np.flatnonzero(np.diff(mask.astype(int))) + 1
    starts = np.concatenate(([0], edges))
    stops = np.concatenate((edges + 1, [mask.size]))
    return [slice(a, min(b, mask.size)) for a, b in zip(starts, stops, strict=True)]


def branch_plot(branch: Branch, path: str | Path, *, param: str, diagram=None,
                title: str = "") -> Path:
    """Two panels: l1 (m) of the orbit at phase 0 and |mu| against ``param``; ``diagram``: an
    ``orbit_diagram.nc`` Dataset of ``pendulab sweep`` drawn underneath."""
    fig, (ax, ax_mu) = plt.subplots(2, 1, figsize=(9, 7), sharex=True,
                                    gridspec_kw={"height_ratios": [3, 2]})
    if diagram is not None and (param in diagram or coordinate_name(param) in diagram):
        x = np.asarray(key_coordinate(diagram, param).values, float)
        l1 = np.asarray(diagram["l1"].values, float)
        ax.plot(np.repeat(x, l1.shape[1]), l1.ravel(), ".", ms=0.8, mew=0, color="0.6",
                rasterized=True, label="brute-force orbit diagram")
    p, l1 = branch.p, branch.y[:, 0] if branch.y.size else np.empty(0)
    for k, run in enumerate(_runs(branch.stable)):
        stable = bool(branch.stable[run.start])
        ax.plot(p[run], l1[run], "-" if stable else "--", color="k", lw=1.2,
                label=("stable" if stable else "unstable") + f" period-{branch.period} orbit"
                if k < 2 else None)
    for b in branch.bifurcations:
        marker, colour = MARKERS[b.kind]
        ax.plot(b.p, b.y[0], marker, color=colour, ms=7, mfc="none", mew=1.5,
                label=f"{b.kind} {b.p:.6g}")
        ax_mu.axvline(b.p, color=colour, lw=0.8, ls=":")
    ax.set_ylabel(r"$l_1$ at phase 0 [m]")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(title or "continuation")
    if branch.multipliers.size:
        # dots: joining the moduli sorted by size would draw false kinks where they cross
        ax_mu.plot(np.repeat(p, branch.multipliers.shape[1]), np.abs(branch.multipliers).ravel(),
                   ".", ms=2.0, color="C0")
    ax_mu.axhline(1.0, color="k", lw=0.6)
    ax_mu.set_xlabel(param)
    ax_mu.set_ylabel(r"$|\mu|$")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)
