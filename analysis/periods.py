"""Period detection on stroboscopic sequences and a distance between stroboscopic point sets.

Integration error matters here (docs/physics.md): even a stable period-1 orbit's
stroboscopic points spread over 2.7e-3 m at rtol = 1.5e-6 (weak contraction lets the error walk
along the slow direction), far more than ``atol``. Hence two ways to set the tolerance of
:func:`detect_period`:

- ``tol=<float>``: an absolute distance, in the units of the samples (m, rad, m/s ...). Scale it
  to the integration error, e.g. ``tol = C * (atol + rtol * max|x|)`` with ``C`` of order 1e3
  for weakly contracting orbits, or a few times the spread of a known period-1 run;
- ``tol=None``: the robust option. The points are clustered (single linkage,
  ``scipy.cluster.hierarchy``); a cut is accepted where the merge heights jump by at least
  ``gap_ratio`` (clusters much tighter than their separation), and the number of clusters is the
  period if the cluster labels repeat with exactly that period and every cluster is small: its
  bounding-box diagonal at most ``rel_tol`` times the RMS size of the points (about the origin;
  for states near the origin pass ``tol`` instead). Single linkage follows a slow drift inside
  a cluster, so the spread itself does not need to be known. A lone cluster (period 1) has no
  gap to measure and is accepted on the size criterion alone. Without a size criterion a
  banded chaotic attractor, whose bands are visited in a fixed order, would pass as periodic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SetDistance", "detect_period", "set_distance"]

FloatArray = NDArray[np.float64]


def _as_points(samples: ArrayLike) -> FloatArray:
    x = np.asarray(samples, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2:
        raise ValueError(f"samples must be 1-D or (n_samples, n_dims), got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("samples contain NaN or inf")
    return x


def _period_direct(x: FloatArray, max_period: int, tol: float) -> int:
    n = x.shape[0]
    for p in range(1, max_period + 1):
        # Ask for at least two full cycles so that a period is seen to repeat at all.
        if n < 2 * p:
            break
        if np.max(np.linalg.norm(x[p:] - x[:-p], axis=1)) <= tol:
            return p
    return 0


def _labels_have_period(labels: NDArray[np.int32], p: int) -> bool:
    """True if the label sequence repeats with period p and one cycle visits p clusters."""
    if labels.size < 2 * p:
        return False
    return bool(np.all(labels[p:] == labels[:-p])) and np.unique(labels[:p]).size == p


def _diagonal(x: FloatArray) -> float:
    """Bounding-box diagonal of a point set, a cheap upper bound of its diameter."""
    return float(np.linalg.norm(np.ptp(x, axis=0)))


def _period_clustered(x: FloatArray, max_period: int, gap_ratio: float, rel_tol: float) -> int:
    n = x.shape[0]
    scale = float(np.sqrt(np.mean(np.sum(x * x, axis=1))))
    limit = rel_tol * scale
    if n >= 2:
        # imported where used: scipy.cluster takes ~0.6 s to import, this module is numpy only
        from scipy.cluster.hierarchy import fcluster, linkage

        z = linkage(x, method="single")
        heights = z[:, 2]  # non-decreasing for single linkage
        tiny = 1e-12 * max(scale, 1e-300)
        # Finest clustering first: a period-4 orbit can also be cut into 2 groups whose labels
        # alternate, and that coarse cut must not win.
        for c in range(min(max_period, n // 2), 1, -1):
            below, above = heights[n - c - 1], heights[n - c]
            if above < gap_ratio * max(below, tiny):
                continue
            labels = fcluster(z, t=c, criterion="maxclust")
            # Tight clusters as well as a repeating sequence: a banded chaotic attractor also
            # visits separated bands in a fixed order, but its bands are wide.
            if _labels_have_period(labels, c) and all(
                _diagonal(x[labels == label]) <= limit for label in np.unique(labels)
            ):
                return c
    if n >= 2 and _diagonal(x) <= limit:
        return 1
    return 0


def detect_period(
    samples: ArrayLike,
    max_period: int = 64,
    tol: float | None = None,
    *,
    gap_ratio: float = 10.0,
    rel_tol: float = 1e-2,
) -> int:
    """Period of a stroboscopic sequence, 0 if none up to ``max_period`` (quasi-periodic/chaos).

    Args:
        samples: the recorded stroboscopic points in time order, shape ``(N,)`` or ``(N, d)``
            (SI units of the state, e.g. m, rad, m/s; mixed units are compared by Euclidean
            distance, so rescale coordinates first if their sizes differ wildly).
        max_period: largest period looked for. A period ``p`` needs ``N >= 2 p`` samples.
        tol: absolute tolerance: the smallest ``p`` with ``|x_{n+p} - x_n| <= tol`` for every
            recorded ``n`` is returned. ``None`` selects the robust clustering criterion (see
            the module docstring).
        gap_ratio: robust mode: how many times the separation between clusters must exceed
            the largest single-linkage merge inside them.
        rel_tol: robust mode: largest bounding-box diagonal of a cluster (the whole set for
            period 1), relative to the RMS norm of the points.
    """
    if max_period < 1:
        raise ValueError(f"max_period must be >= 1, got {max_period}")
    x = _as_points(samples)
    if tol is None:
        return _period_clustered(x, max_period, gap_ratio, rel_tol)
    if tol < 0.0:
        raise ValueError(f"tol must be >= 0, got {tol}")
    return _period_direct(x, max_period, float(tol))


@dataclass(frozen=True)
class SetDistance:
    """Two distances between point sets, in the units of the points.

    Attributes:
        mean: symmetric mean nearest-neighbour distance, the average over both directions of
            the mean distance from a point of one set to the nearest point of the other. Use
            this one for gating (regression checks, engine-vs-reference): it degrades gracefully
            with a few stray points (a transient left in) and compares chaotic clouds sensibly.
        hausdorff: Hausdorff distance, the largest such nearest-neighbour distance; strict,
            dominated by the single worst point; reported for information.
    """

    mean: float
    hausdorff: float


def set_distance(a: ArrayLike, b: ArrayLike) -> SetDistance:
    """Distance between two stroboscopic (or Poincare) point sets, shapes (N, d) and (M, d).

    Meaningful for periodic sets (a few tight clusters: both numbers are about the offset
    between matching clusters) and for chaotic or quasi-periodic clouds (the numbers shrink
    towards the sampling density as the sets agree). Identical sets give 0; a set and its
    translate by a shift smaller than the gaps between its points give the shift length.
    """
    pa, pb = _as_points(a), _as_points(b)
    if pa.shape[1] != pb.shape[1]:
        raise ValueError(f"point dimensions differ: {pa.shape[1]} vs {pb.shape[1]}")
    if pa.shape[0] == 0 or pb.shape[0] == 0:
        raise ValueError("both point sets must be non-empty")
    from scipy.spatial import cKDTree

    d_ab, _ = cKDTree(pb).query(pa)
    d_ba, _ = cKDTree(pa).query(pb)
    return SetDistance(
        mean=0.5 * (float(np.mean(d_ab)) + float(np.mean(d_ba))),
        hausdorff=max(float(np.max(d_ab)), float(np.max(d_ba))),
    )
