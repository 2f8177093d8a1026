"""One colour per backend, used by every figure that draws backends (the validation report,
the demo's overlay, the per-backend plots), so that a backend reads the same everywhere.

The reference (the truth) is black; the three bundled engines take the first tab10 colours
that are not easily confused with each other; a third-party engine gets one of the remaining
tab10 colours, chosen from a checksum of its name so that it keeps the same colour in every
figure and every run whatever the set of backends drawn with it.
"""

from __future__ import annotations

import zlib

__all__ = ["BACKEND_COLORS", "EXTRA_COLORS", "backend_color", "backend_style"]

BACKEND_COLORS: dict[str, str] = {
    "reference": "#000000",
    "mujoco": "#d62728",  # red
    "exudyn": "#1f77b4",  # blue
    "pymunk": "#2ca02c",  # green
}
EXTRA_COLORS: tuple[str, ...] = ("#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22",
                                 "#ff7f0e")


def backend_color(name: str) -> str:
    """The hex colour of backend ``name`` (a stable pick from :data:`EXTRA_COLORS` for a
    backend not bundled with pendulab)."""
    if name in BACKEND_COLORS:
        return BACKEND_COLORS[name]
    return EXTRA_COLORS[zlib.crc32(name.encode()) % len(EXTRA_COLORS)]


def backend_style(name: str) -> dict[str, object]:
    """matplotlib line keywords of backend ``name``: its colour; the reference drawn wide and
    translucent underneath so that the engines' lines on top of it stay visible."""
    if name == "reference":
        return {"color": BACKEND_COLORS["reference"], "lw": 2.2, "alpha": 0.35, "zorder": 1}
    return {"color": backend_color(name), "lw": 0.9, "zorder": 2}
