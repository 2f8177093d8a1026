"""Geometry of the rig in the model frame (m; origin O on the slider line, X right, Y DOWN).

- fixed pulley O1 at (-s, 0), moving pulley O2 at (X0, 0) on the slider;
- M hangs under O1: yM = Ln - s - X0 - l1 while the cable is taut;
- m1 at r1 = (X0 + l1 sin phi1, l1 cos phi1);
- m2 at r2 = r1 + L2 (sin phi2, cos phi2), L2 = l20 + l2 (l2 is the link's extension).

Engines report world positions; :func:`generalized_from_positions` maps them back to the
generalized coordinates, so every comparison happens in the same coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Positions:
    """World positions (m) of every body, model frame, arrays over samples."""

    xM: np.ndarray
    yM: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    x2: np.ndarray
    y2: np.ndarray


def positions(q, X0, s: float, Ln: float, l20: float, yM=None) -> Positions:
    """Positions of M, m1 and m2 from q = [l1, l2, phi1, phi2] (shape (4,) or (4, n)).

    ``yM`` overrides M's position when the cable is slack (M then moves on its own).
    """
    l1, l2, phi1, phi2 = (np.asarray(v, dtype=float) for v in q)
    X0 = np.asarray(X0, dtype=float)
    x1 = X0 + l1 * np.sin(phi1)
    y1 = l1 * np.cos(phi1)
    L2 = l20 + l2
    x2 = x1 + L2 * np.sin(phi2)
    y2 = y1 + L2 * np.cos(phi2)
    ym = Ln - s - X0 - l1 if yM is None else np.asarray(yM, dtype=float)
    xm = np.full_like(ym, -s)
    return Positions(xm, ym, x1, y1, x2, y2)


def velocities(q, qd, X0_dot, l20: float) -> dict[str, np.ndarray]:
    """Velocities (m/s) of M, m1 and m2 of the taut rig."""
    l1, l2, phi1, phi2 = (np.asarray(v, dtype=float) for v in q)
    l1d, l2d, p1d, p2d = (np.asarray(v, dtype=float) for v in qd)
    s1, c1 = np.sin(phi1), np.cos(phi1)
    s2, c2 = np.sin(phi2), np.cos(phi2)
    L2 = l20 + l2
    vx1 = X0_dot + l1d * s1 + l1 * p1d * c1
    vy1 = l1d * c1 - l1 * p1d * s1
    vx2 = vx1 + l2d * s2 + L2 * p2d * c2
    vy2 = vy1 + l2d * c2 - L2 * p2d * s2
    return {"vyM": -X0_dot - l1d, "vx1": vx1, "vy1": vy1, "vx2": vx2, "vy2": vy2}


def cable_length(yM, X0, l1, s: float):
    """Length (m) of the cable path M -> O1 -> O2 -> m1 (equals Ln while taut)."""
    return np.asarray(yM) + s + np.asarray(X0) + np.asarray(l1)


def generalized_from_positions(X0, x1, y1, x2=None, y2=None, l20: float = 0.0,
                               y_slider=0.0) -> dict[str, np.ndarray]:
    """The inverse map: world positions -> (l1, phi1, l2, phi2) (m, rad).

    ``y_slider`` is the slider line's Y (0 in the model frame; tracked videos may differ).
    """
    X0 = np.asarray(X0, dtype=float)
    dx1 = np.asarray(x1, dtype=float) - X0
    dy1 = np.asarray(y1, dtype=float) - y_slider
    out = {"l1": np.hypot(dx1, dy1), "phi1": np.arctan2(dx1, dy1)}
    if x2 is not None and y2 is not None:
        dx2 = np.asarray(x2, dtype=float) - np.asarray(x1, dtype=float)
        dy2 = np.asarray(y2, dtype=float) - np.asarray(y1, dtype=float)
        out["l2"] = np.hypot(dx2, dy2) - l20
        out["phi2"] = np.arctan2(dx2, dy2)
    return out


def accelerations(q, qd, qdd, X0_ddot, l20: float) -> dict[str, np.ndarray]:
    """Accelerations (m/s^2) of m1 and m2 (and M's yM'') from the generalized solution."""
    l1, l2, phi1, phi2 = (np.asarray(v, dtype=float) for v in q)
    l1d, l2d, p1d, p2d = (np.asarray(v, dtype=float) for v in qd)
    l1dd, l2dd, p1dd, p2dd = (np.asarray(v, dtype=float) for v in qdd)
    s1, c1 = np.sin(phi1), np.cos(phi1)
    s2, c2 = np.sin(phi2), np.cos(phi2)
    L2 = l20 + l2
    # r1 = X0 ex + l1 e1 with e1 = (s1, c1); e1' = phi1' n1, n1 = (c1, -s1)
    ax1 = X0_ddot + (l1dd - l1 * p1d**2) * s1 + (l1 * p1dd + 2 * l1d * p1d) * c1
    ay1 = (l1dd - l1 * p1d**2) * c1 - (l1 * p1dd + 2 * l1d * p1d) * s1
    ax2 = ax1 + (l2dd - L2 * p2d**2) * s2 + (L2 * p2dd + 2 * l2d * p2d) * c2
    ay2 = ay1 + (l2dd - L2 * p2d**2) * c2 - (L2 * p2dd + 2 * l2d * p2d) * s2
    return {"ax1": ax1, "ay1": ay1, "ax2": ax2, "ay2": ay2, "ayM": -X0_ddot - l1dd}
