"""Colours and stated sizes of the rig's parts, shared by every renderer (the MuJoCo video and
the pymunk drawing), so that a part looks the same in every picture of the rig.

The marker colours are the paper's (green slider, red m1, blue m2) and equal the drawing
colours of :data:`pendulab.vision.markers.DEFAULT_MARKERS`, whose HSV ranges track them; the
counterweight's yellow is not tracked. The other parts are low-saturation greys, copper and
a light backdrop, chosen to stay outside every marker's HSV range.
"""

from __future__ import annotations

import math

__all__ = ["BOB_TINT", "MASS_DENSITY", "PULLEY_RADIUS", "RIG_COLORS", "rgb01", "rgba255",
           "sphere_radius", "tint01"]

#: sRGB (0..255) of each part of the rig
RIG_COLORS: dict[str, tuple[int, int, int]] = {
    "slider": (0, 200, 0),
    "m1": (220, 30, 30),
    "m2": (30, 60, 230),
    "M": (242, 204, 26),
    "steel": (170, 174, 182),
    "frame": (64, 68, 76),
    "copper": (184, 115, 51),
    "cable": (20, 20, 22),
    "link": (60, 60, 66),
    "backdrop": (226, 228, 232),
    "backdrop_grid": (204, 207, 213),
}

#: density (kg/m^3) of the masses' spheres as drawn: steel, so a sphere of mass m has the
#: radius of a steel ball of that mass (the physics treats m1, m2 and M as point masses)
MASS_DENSITY = 7850.0
#: radius (m) of the drawn pulleys O1 and O2 (the physics uses zero-radius sheaves)
PULLEY_RADIUS = 0.025


def sphere_radius(mass: float, density: float = MASS_DENSITY) -> float:
    """Radius (m) of a solid sphere of ``mass`` (kg) at ``density`` (kg/m^3)."""
    return (3.0 * float(mass) / (4.0 * math.pi * float(density))) ** (1.0 / 3.0)


def rgb01(part: str, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """RGBA in 0..1 of ``part`` (MuJoCo materials, matplotlib)."""
    r, g, b = RIG_COLORS[part]
    return (r / 255.0, g / 255.0, b / 255.0, float(alpha))


#: share of a marker colour in the tint of its steel body: the bodies read as the same part
#: as their markers, at an HSV saturation (< 0.36) below every marker range's (>= 120/255)
BOB_TINT = 0.3


def tint01(part: str, share: float = BOB_TINT) -> tuple[float, float, float, float]:
    """RGBA (0..1) of steel tinted by ``share`` of the colour of ``part``."""
    c, st = rgb01(part), rgb01("steel")
    return (*(share * a + (1.0 - share) * b for a, b in zip(c[:3], st[:3])), 1.0)


def rgba255(part: str, alpha: int = 255) -> tuple[int, int, int, int]:
    """RGBA in 0..255 of ``part`` (pymunk shape colours)."""
    return (*RIG_COLORS[part], int(alpha))
