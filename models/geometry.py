"""Geometry of the rig in the model frame (m; origin O on the slider line, X right, Y DOWN).

- fixed pulley O1 at (-s, 0), moving pulley O2 at (X0, 0) on the slider;
- M hangs under O1: yM = Ln - s - X0 - l1 while the cable is taut;
- m1 at r1 = (X0 + l1 sin phi1, l1 cos phi1);
- m2 at r2 = r1 + L2 (sin phi2, cos phi2), L2 = l20 + l2 (l2 is the link's extension).

Engines report world positions and velocities (:class:`WorldState`); :func:`generalized_state`
maps them back to the generalized coordinates and rates, so every comparison happens in the same
coordinates, and :func:`mechanical_energy` is the bodies' energy from the same world state.
"""

from __future__ import annotations

import dataclasses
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


@dataclass(frozen=True)
class WorldState:
    """Positions (m) and velocities (m/s) of the slider (O2), M, m1 and m2 in the model frame,
    arrays over samples. The m2 fields are None when the rig has no m2 (connection "none")."""

    X0: np.ndarray
    X0_dot: np.ndarray
    xM: np.ndarray
    yM: np.ndarray
    yM_dot: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    vx1: np.ndarray
    vy1: np.ndarray
    x2: np.ndarray | None = None
    y2: np.ndarray | None = None
    vx2: np.ndarray | None = None
    vy2: np.ndarray | None = None

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is not None:
                object.__setattr__(self, f.name, np.asarray(v, dtype=float))

    @classmethod
    def empty(cls, has_m2: bool) -> WorldState:
        """No samples (a run that stopped before its first output time)."""
        e = np.zeros(0)
        return cls(e, e, e, e, e, e, e, e, e, *((e, e, e, e) if has_m2 else ()))

    @classmethod
    def from_rows(cls, rows: list[dict[str, float | None]], has_m2: bool) -> WorldState:
        """From one dict of the fields per sample (m2's fields ignored without m2)."""
        if not rows:
            return cls.empty(has_m2)
        names = [f.name for f in dataclasses.fields(cls)]
        if not has_m2:
            names = names[:9]
        return cls(**{k: np.array([row[k] for row in rows], dtype=float) for k in names})

    @property
    def has_m2(self) -> bool:
        return self.x2 is not None

    def head(self, n: int) -> WorldState:
        """The first ``n`` samples."""
        return WorldState(**{f.name: None if getattr(self, f.name) is None
                             else getattr(self, f.name)[:n] for f in dataclasses.fields(self)})

    def positions(self, l20: float) -> dict[str, np.ndarray]:
        """xM ... y2 (m); without m2, m2 is reported where :func:`positions` puts it with
        l2 = phi2 = 0 (l20 straight below m1)."""
        x2, y2 = (self.x2, self.y2) if self.has_m2 else (self.x1, self.y1 + l20)
        return {"xM": self.xM, "yM": self.yM, "x1": self.x1, "y1": self.y1, "x2": x2, "y2": y2}


def _polar_rates(dx, dy, dvx, dvy) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Length, angle atan2(dx, dy) from the Y axis, and their rates, of a relative vector."""
    r = np.hypot(dx, dy)
    # d/dt atan2(dx, dy) = (dy dx' - dx dy') / (dx^2 + dy^2)
    return r, np.arctan2(dx, dy), (dx * dvx + dy * dvy) / r, (dy * dvx - dx * dvy) / r**2


def generalized_state(w: WorldState, l20: float) -> np.ndarray:
    """(n, 8) [l1, l2, phi1, phi2, l1', l2', phi1', phi2'] from world positions and velocities,
    analytically (no differencing). Without m2, l2, phi2 and their rates are 0."""
    y = np.zeros((np.size(w.X0), 8))
    y[:, 0], y[:, 2], y[:, 4], y[:, 6] = _polar_rates(w.x1 - w.X0, w.y1, w.vx1 - w.X0_dot,
                                                      w.vy1)
    if w.has_m2:
        L2, y[:, 3], y[:, 5], y[:, 7] = _polar_rates(w.x2 - w.x1, w.y2 - w.y1, w.vx2 - w.vx1,
                                                     w.vy2 - w.vy1)
        y[:, 1] = L2 - l20
    return y


def mechanical_energy(w: WorldState, rig) -> np.ndarray:
    """Kinetic plus gravitational energy (J) of M, m1 and m2 from the world state (Y down:
    U = -m g Y); M's own velocity, so it stays right while the cable is slack. The link's
    elastic energy is the caller's (it depends on what the link is)."""
    E = 0.5 * rig.M * w.yM_dot**2 - rig.M * rig.g * w.yM
    E = E + 0.5 * rig.m1 * (w.vx1**2 + w.vy1**2) - rig.m1 * rig.g * w.y1
    if w.has_m2:
        E = E + 0.5 * rig.m2 * (w.vx2**2 + w.vy2**2) - rig.m2 * rig.g * w.y2
    return E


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
