"""Poincare sections as scipy-style events, section points from event logs or from sampled
orbits, and their plots.

A :class:`Hyperplane` is the same kind of small event object as the l1 bounds: a callable
``(t, y) -> float`` with ``terminal`` and ``direction`` attributes, so it goes unchanged into
``solve_ivp(events=...)`` and into the reference integrator's event list.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pendulab.trajectory import COORDINATES, RATES

__all__ = [
    "STATE_NAMES",
    "Hyperplane",
    "phase_plane_plot",
    "poincare_plot",
    "poincare_points_from_events",
    "section_crossings",
]

FloatArray = NDArray[np.float64]

#: Order of the rig's 8-D state ``y`` (docs/physics.md), taken from the Trajectory's variables.
STATE_NAMES: tuple[str, ...] = (*COORDINATES, *RATES)


def _index(coordinate: int | str) -> int:
    if isinstance(coordinate, str):
        try:
            return STATE_NAMES.index(coordinate)
        except ValueError:
            raise ValueError(f"unknown state name {coordinate!r}; known: {STATE_NAMES}") from None
    return int(coordinate)


@dataclass(frozen=True, eq=False)
class Hyperplane:
    """The section ``normal . y = offset``, crossed in the sense of ``direction``.

    ``__call__(t, y)`` returns ``normal . y - offset`` (units of the state times those of the
    normal), whose zeros are the crossings. ``direction`` follows scipy: +1 counts crossings
    where that value increases, -1 where it decreases, 0 both. ``terminal`` is False: a section
    records, it does not stop the integration.
    """

    normal: FloatArray
    offset: float = 0.0
    direction: float = 0.0
    terminal: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        normal = np.asarray(self.normal, dtype=float).ravel()
        if normal.size == 0 or not np.any(normal):
            raise ValueError("the section normal must be a non-zero vector")
        if self.direction not in (-1, 0, 1):
            raise ValueError(f"direction must be -1, 0 or +1, got {self.direction}")
        object.__setattr__(self, "normal", normal)

    @classmethod
    def coordinate(
        cls, coordinate: int | str, value: float = 0.0, direction: float = 0.0, n_state: int = 8
    ) -> Hyperplane:
        """The section ``y[coordinate] = value``, e.g. ``Hyperplane.coordinate("phi1", 0, +1)``.

        ``coordinate`` is an index or one of :data:`STATE_NAMES`; ``value`` is in its SI unit.
        """
        normal = np.zeros(n_state)
        normal[_index(coordinate)] = 1.0
        return cls(normal, float(value), direction)

    def __call__(self, t: float, y: ArrayLike) -> float:
        return float(np.dot(self.normal, np.asarray(y, dtype=float)) - self.offset)


def poincare_points_from_events(
    t_events: Sequence[ArrayLike] | ArrayLike,
    y_events: Sequence[ArrayLike] | ArrayLike,
    *,
    event_index: int = 0,
    coordinates: Sequence[int | str] | None = None,
    t_min: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """Section times and points from an event log.

    Args:
        t_events, y_events: either scipy's ``sol.t_events`` / ``sol.y_events`` (one entry per
            event function) or, for a single event, its arrays of shape ``(m,)`` and
            ``(m, n)``.
        event_index: which event of a list is the section.
        coordinates: indices or :data:`STATE_NAMES` to keep (e.g. ``("l1", "l1_dot")``);
            default all.
        t_min: crossings before this time, s, are dropped (the transient).

    Returns:
        ``(t, points)``: crossing times, s, shape ``(m,)``, and points, shape ``(m, len(coords))``.
    """
    if isinstance(t_events, list | tuple):
        t = np.asarray(t_events[event_index], dtype=float)
        y = np.asarray(y_events[event_index], dtype=float)  # type: ignore[index]
    else:
        t = np.asarray(t_events, dtype=float)
        y = np.asarray(y_events, dtype=float)
    t = t.ravel()
    if y.ndim != 2 or y.shape[0] != t.size:
        raise ValueError(f"event states must have shape ({t.size}, n), got {y.shape}")
    keep = t >= t_min
    t, y = t[keep], y[keep]
    if coordinates is not None:
        y = y[:, [_index(c) for c in coordinates]]
    return t, y


def section_crossings(t: ArrayLike, y: ArrayLike, plane: Hyperplane
                      ) -> tuple[FloatArray, FloatArray]:
    """Crossings of ``plane`` by an orbit sampled at times ``t`` (s, shape (q,)), states ``y``
    (shape (q, n)): the roots of a cubic spline (scipy) through ``plane(y)`` in the plane's
    sense, and the states there from a cubic spline through y. For orbits that have no event
    location of their own (the engines'). Returns (times s, shape (m,); states, (m, n))."""
    from scipy.interpolate import CubicSpline

    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float)
    if t.size < 4:
        return np.zeros(0), np.zeros((0, y.shape[1]))
    normal = np.zeros(y.shape[1])
    normal[: plane.normal.size] = plane.normal
    g = CubicSpline(t, y @ normal - plane.offset)
    roots = np.unique(g.roots(extrapolate=False))
    if plane.direction:
        roots = roots[np.sign(g(roots, 1)) == np.sign(plane.direction)]
    return roots, CubicSpline(t, y, axis=0)(roots)


def phase_plane_plot(
    ax: Any,
    x: ArrayLike,
    v: ArrayLike,
    *,
    xlabel: str = r"$l_1$ [m]",
    ylabel: str = r"$\dot l_1$ [m/s]",
    **plot_kwargs: Any,
) -> Any:
    """Phase-plane curve ``(x, v)`` on a matplotlib ``Axes`` (Fig. 10 style); returns the line.

    Only the given axes are drawn on, so the caller chooses the backend (Agg in tests).
    """
    kwargs = {"linewidth": 0.5, "color": "C0"} | plot_kwargs
    (line,) = ax.plot(np.asarray(x), np.asarray(v), **kwargs)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return line


def poincare_plot(
    ax: Any,
    points: ArrayLike,
    *,
    xlabel: str = r"$l_1$ [m]",
    ylabel: str = r"$\dot l_1$ [m/s]",
    **scatter_kwargs: Any,
) -> Any:
    """Scatter of section points, shape ``(m, 2)``, on a matplotlib ``Axes`` (Fig. 11 style)."""
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must have shape (m, 2), got {p.shape}")
    kwargs = {"s": 1.0, "color": "k", "marker": ".", "linewidths": 0} | scatter_kwargs
    artist = ax.scatter(p[:, 0], p[:, 1], **kwargs)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return artist
