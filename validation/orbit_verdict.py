"""The verdict of one omega of an engine's orbit diagram against the reference's.

Per pass (up or down) and omega, from the detected periods (-1: a gap, the run ended at a
bound; 0: no period up to the preset's ``max_period``), the recorded world positions of m1 and
m2 (m) and the recorded l1 (m):

- ``agree``: the same period p >= 1 on both sides and the mean set distance
  (:func:`pendulab.analysis.periods.set_distance`) at most :data:`AGREE_DISTANCE`; a gap on
  both sides (both runs end at the same bound) agrees too;
- ``chaotic-both``: period 0 on both sides (chaotic, quasi-periodic or still drifting) and
  matching statistics: the mean and the range of the recorded l1 each within
  :func:`l1_tolerance` of the reference's. Points of a chaotic cloud cannot be matched one by
  one (the engine's orbit separates from the reference's at lambda_1), its statistics can;
- ``disagree``: anything else (another period, the same period but another orbit, a one-sided
  gap, period 0 on one side only, clouds of different size).

An omega's verdict over both passes is the worse of the two (disagree, then chaotic-both).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["AGREE", "CHAOTIC_BOTH", "DISAGREE", "VERDICTS", "AGREE_DISTANCE",
           "L1_STAT_RTOL", "L1_STAT_ATOL", "l1_tolerance", "pass_verdict", "omega_verdict"]

AGREE, CHAOTIC_BOTH, DISAGREE = "agree", "chaotic-both", "disagree"
VERDICTS = (AGREE, CHAOTIC_BOTH, DISAGREE)

#: Largest mean set distance (m) of two periodic orbits that are the same orbit. On the ci
#: preset (period 1 at 8.05-8.2 rad/s) the engines at their accurate options sit 2.7e-7
#: (pymunk) to 2.9e-5 m (MuJoCo, largest) from the reference; MuJoCo at a 10x coarser
#: timestep (1e-3 s) reached 1.6e-3 m at 8.05 rad/s (a 24-period trial of the preset), while
#: the period-1 orbit itself moves by ~0.15 m in l1 across 8.05-8.2 rad/s: 1 mm lies between
#: an engine's accurate error and another orbit.
AGREE_DISTANCE = 1e-3
#: The l1 statistics of two chaotic clouds match within this fraction of the reference's
#: recorded l1 range (a 100-sample record of a chaotic orbit estimates its range to about
#: 10 %), and never closer than :data:`L1_STAT_ATOL` (m).
L1_STAT_RTOL = 0.1
L1_STAT_ATOL = 1e-3


def l1_tolerance(l1_ref: np.ndarray) -> float:
    """How far (m) the mean and the range of an engine's chaotic l1 may be from the
    reference's."""
    return max(L1_STAT_RTOL * float(np.ptp(l1_ref)), L1_STAT_ATOL)


def pass_verdict(period_ref: int, period_eng: int, distance: float,
                 l1_ref: np.ndarray | None, l1_eng: np.ndarray | None) -> str:
    """The verdict of one pass at one omega (see the module docstring); ``distance``: the
    mean set distance (m, NaN where a side is a gap)."""
    if period_ref < 0 or period_eng < 0:
        return AGREE if period_ref < 0 and period_eng < 0 else DISAGREE
    if period_ref != period_eng:
        return DISAGREE
    if period_ref > 0:
        return AGREE if math.isfinite(distance) and distance <= AGREE_DISTANCE else DISAGREE
    assert l1_ref is not None and l1_eng is not None
    tol = l1_tolerance(l1_ref)
    same_mean = abs(float(np.mean(l1_eng)) - float(np.mean(l1_ref))) <= tol
    same_range = abs(float(np.ptp(l1_eng)) - float(np.ptp(l1_ref))) <= tol
    return CHAOTIC_BOTH if same_mean and same_range else DISAGREE


def omega_verdict(per_pass: list[str]) -> str:
    """One omega's verdict over its passes: the worst of them."""
    for v in (DISAGREE, CHAOTIC_BOTH):
        if v in per_pass:
            return v
    return AGREE
