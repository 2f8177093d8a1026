"""Period detection on stroboscopic sequences and a distance between stroboscopic point sets.

Integration error matters here (docs/physics.md): even a stable period-1 orbit's
stroboscopic points spread over 2.7e-3 m at rtol = 1.5e-6 (weak contraction lets the error walk
along the slow direction), far more than ``atol``. Hence two ways to set the tolerance of
:func:`detect_period`:

- ``tol=<float>``: an absolute distance, in the units of the samples (m, rad, m/s ...). Scale it
  to the integration error, e.g. ``tol = C * (atol + rtol * max|x|)`` with ``C`` of order 1e3
  for weakly contracting orbits, or a few times the spread of a known period-1 run;
- ``tol=None``: the robust option. The smallest period ``p`` is accepted whose recurrence
  distance (the largest bounding-box diagonal of the points of one phase, ``x_n, x_{n+p},
  x_{n+2p}, ...``; it bounds every ``|x_{n+kp} - x_n|``) is at most the threshold
  :func:`recurrence_threshold`: the larger of ``rel_tol`` times the attractor's size (the RMS
  norm of the points) and ``noise_factor (atol + rtol max|x|)``, the spread integration error
  can give (pass the run's ``rtol``, ``atol``). Smallest first: point spreads far below the
  threshold (2e-5 m on the period-1 orbit of Fig. 9, where a search for the finest clustering
  once read period 1, 2 or 3 depending on the chain) cannot split one point into several.
  Phases closer together than the threshold are not resolved: such a period-doubled orbit
  reads as the lower period. A slow drift (a torus with a rotation number near a rational, a
  transient left in) fails because a whole phase must fit under the threshold, not only
  successive returns; a banded chaotic attractor, whose bands are visited in a fixed order,
  fails on its band widths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SetDistance", "detect_period", "recurrence_distance", "recurrence_threshold",
           "set_distance"]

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


def _diagonal(x: FloatArray) -> float:
    """Bounding-box diagonal of a point set, a cheap upper bound of its diameter."""
    return float(np.linalg.norm(np.ptp(x, axis=0)))


def recurrence_distance(x: FloatArray, p: int) -> float:
    """Largest bounding-box diagonal over the p phases ``x[j::p]`` of a sequence (units of x)."""
    return max(_diagonal(x[j::p]) for j in range(p))


def recurrence_threshold(samples: ArrayLike, *, rel_tol: float = 1e-2,
                         rtol: float | None = None, atol: float | None = None,
                         noise_factor: float = 1e3) -> float:
    """Largest recurrence distance the robust mode accepts (units of the samples).

    ``rel_tol`` times the attractor's size (RMS norm of the points about the origin), raised to
    ``noise_factor (atol + rtol max|x|)`` where the integration tolerances are given: weak
    contraction lets the error of a period-1 orbit walk about 1e3 times the local error.
    """
    x = _as_points(samples)
    size = float(np.sqrt(np.mean(np.sum(x * x, axis=1)))) if x.size else 0.0
    limit = rel_tol * size
    if rtol is not None or atol is not None:
        amax = float(np.max(np.abs(x))) if x.size else 0.0
        limit = max(limit, noise_factor * ((atol or 0.0) + (rtol or 0.0) * amax))
    return limit


def _period_recurrent(x: FloatArray, max_period: int, limit: float) -> int:
    n = x.shape[0]
    for p in range(1, max_period + 1):
        # at least two full cycles, so that a period is seen to repeat at all
        if n < 2 * p:
            break
        if recurrence_distance(x, p) <= limit:
            return p
    return 0


def detect_period(
    samples: ArrayLike,
    max_period: int = 64,
    tol: float | None = None,
    *,
    rel_tol: float = 1e-2,
    rtol: float | None = None,
    atol: float | None = None,
    noise_factor: float = 1e3,
) -> int:
    """Period of a stroboscopic sequence, 0 if none up to ``max_period`` (quasi-periodic/chaos).

    Args:
        samples: the recorded stroboscopic points in time order, shape ``(N,)`` or ``(N, d)``
            (SI units of the state, e.g. m, rad, m/s; mixed units are compared by Euclidean
            distance, so rescale coordinates first if their sizes differ wildly).
        max_period: largest period looked for. A period ``p`` needs ``N >= 2 p`` samples.
        tol: absolute tolerance: the smallest ``p`` with ``|x_{n+p} - x_n| <= tol`` for every
            recorded ``n`` is returned. ``None`` selects the robust recurrence criterion (see
            the module docstring and :func:`recurrence_threshold`).
        rel_tol: robust mode: the threshold relative to the RMS norm of the points.
        rtol, atol: robust mode: the integration tolerances of the run (relative, and in the
            units of the samples), which raise the threshold to ``noise_factor`` times the
            local error bound; None: the size criterion alone.
        noise_factor: robust mode: how far integration error can walk, in local error bounds.
    """
    if max_period < 1:
        raise ValueError(f"max_period must be >= 1, got {max_period}")
    x = _as_points(samples)
    if tol is None:
        limit = recurrence_threshold(x, rel_tol=rel_tol, rtol=rtol, atol=atol,
                                     noise_factor=noise_factor)
        return _period_recurrent(x, max_period, limit)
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
