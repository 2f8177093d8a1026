"""Branch switching at a period doubling onto the branch of period-2k orbits.

At a period doubling of the period-k map, ``P^k`` has the multiplier -1 with real eigenvector
``v``; the period-2k map ``P^{2k}`` has +1 there and a pitchfork whose new branch leaves the
old one along ``v``. The first orbit of the new branch solves ``P^{2k}(y, p) = y`` on the
hyperplane ``v . (y - y*) = h`` (parameter free), and the continuation starts from it pointing
away from the bifurcation.
"""

from __future__ import annotations

import numpy as np

from .arclength import Branch, ContinuationSettings, _empty, branch_tangent, continue_branch
from .bifurcations import Bifurcation
from .period_map import IteratedMap, PeriodMap
from .shooting import correct_on_branch

__all__ = ["switch_period_doubling"]


def switch_period_doubling(base_map: PeriodMap, bifurcation: Bifurcation, p_stop: float, *,
                           offset: float = 1e-3,
                           settings: ContinuationSettings | None = None) -> Branch:
    """The period-2k branch born at ``bifurcation`` (a period doubling of the period-k branch
    of the one-period map ``base_map``), continued towards ``p_stop``.

    offset: distance (state units) from the period-k orbit along the critical eigenvector at
    which the first period-2k orbit is sought."""
    settings = settings or ContinuationSettings()
    k = bifurcation.period
    n = bifurcation.y.size
    if bifurcation.kind != "period_doubling" or bifurcation.eigenvector is None:
        return _empty(n, "not_a_period_doubling",
                      f"bifurcation kind {bifurcation.kind!r} at p = {bifurcation.p}", 2 * k)
    doubled = IteratedMap(base_map, 2 * k)
    v = bifurcation.eigenvector / np.linalg.norm(bifurcation.eigenvector)
    X_star = np.append(bifurcation.y, bifurcation.p)
    border = np.append(v, 0.0)
    first = correct_on_branch(doubled, X_star + offset * border, border,
                              tol=settings.newton_tol, max_step=10 * offset + 1e-3)
    if not first.converged:
        return _empty(n, "switch_failed", f"no period-{2 * k} orbit next to p = "
                      f"{bifurcation.p}: {first.status.value} {first.message}", 2 * k)
    away = np.append(first.y, first.p) - X_star
    tangent = branch_tangent(first.value, away / np.linalg.norm(away), 1.0)
    return continue_branch(doubled, first.y, bifurcation.p, p_stop, period=2 * k,
                           settings=settings, start=first, tangent=tangent)
