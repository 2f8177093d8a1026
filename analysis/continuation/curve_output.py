"""What ``pendulab continuation --second-param`` adds: ``curves.nc`` (every bifurcation curve's
points along one ``point`` dimension, the curve each belongs to in ``curve``) and
``curves.png`` (the curves in the parameter plane)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from pendulab.trajectory import COORDINATES, RATES  # noqa: E402

from .output import parameter_units  # noqa: E402
from .plot import MARKERS  # noqa: E402
from .two_param import BifurcationCurve  # noqa: E402

__all__ = ["curves_dataset", "curves_plot"]


def curves_dataset(curves: list[BifurcationCurve], *, key: str, key2: str,
                   attrs: dict) -> xr.Dataset:
    """The curves as one Dataset (see the module docstring); ``attrs`` go on it as they are,
    with the kind, status and period of every curve comma-joined (``curve_kinds``, ...)."""
    n_of = [c.p1.size for c in curves]
    cat = (lambda f: np.concatenate([f(c) for c in curves])) if curves else (
        lambda f: np.empty(0))
    y = np.concatenate([c.y for c in curves]) if curves else np.empty((0, 8))
    mu = np.concatenate([c.multipliers for c in curves]) if curves else np.empty((0, 8), complex)
    data = {
        "curve": (("point",), np.repeat(np.arange(len(curves)), n_of),
                  {"long_name": "index of the curve (its kind: attribute curve_kinds)",
                   "units": "1"}),
        "param": (("point",), cat(lambda c: c.p1),
                  {"long_name": f"first parameter {key}", "units": parameter_units(key)}),
        "param2": (("point",), cat(lambda c: c.p2),
                   {"long_name": f"second parameter {key2}", "units": parameter_units(key2)}),
        "kappa": (("point",), cat(lambda c: c.kappa),
                  {"long_name": "cos theta of the Neimark-Sacker pair exp(+-i theta) (NaN for "
                                "fold and period doubling)", "units": "1"}),
        "multiplier_real": (("point", "multiplier"), mu.real,
                            {"long_name": "Floquet multiplier, real part (by decreasing "
                                          "modulus)", "units": "1"}),
        "multiplier_imag": (("point", "multiplier"), mu.imag,
                            {"long_name": "Floquet multiplier, imaginary part", "units": "1"}),
    }
    for j, name in enumerate([*COORDINATES, *RATES][:y.shape[1]]):
        unit = ("m" if name.startswith("l") else "rad") + ("/s" if j >= 4 else "")
        data[name] = (("point",), y[:, j],
                      {"long_name": f"{name} of the orbit at phase 0", "units": unit})
    # comma-joined: netCDF reads a one-element list attribute back as a plain string
    out = dict(attrs, parameter=key, parameter2=key2,
               curve_kinds=",".join(c.kind for c in curves),
               curve_status=",".join(c.status for c in curves),
               curve_message=" | ".join(c.message or "-" for c in curves),
               curve_periods=",".join(str(c.period) for c in curves))
    return xr.Dataset(data, coords={"point": np.arange(y.shape[0]),
                                    "multiplier": np.arange(mu.shape[1])}, attrs=out)


def curves_plot(curves: list[BifurcationCurve], path: str | Path, *, key: str, key2: str,
                title: str = "") -> Path:
    """The curves in the (``key``, ``key2``) plane, one colour per kind, the start marked."""
    fig, ax = plt.subplots(figsize=(7, 5))
    seen: set[str] = set()
    for c in curves:
        marker, colour = MARKERS[c.kind]
        ax.plot(c.p1, c.p2, "-", color=colour, lw=1.4,
                label=c.kind.replace("_", " ") if c.kind not in seen else None)
        if c.p1.size:
            ax.plot(c.p1[0], c.p2[0], marker, color=colour, mfc="none", ms=7)
        seen.add(c.kind)
    ax.set_xlabel(f"{key} [{parameter_units(key)}]")
    ax.set_ylabel(f"{key2} [{parameter_units(key2)}]")
    ax.set_title(title or "bifurcation curves")
    if curves:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)
