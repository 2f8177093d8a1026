"""Bifurcation agreement: where an engine puts the first loss of stability of the Fig. 9 rig's
period-1 orbit, and its leading Floquet multipliers at three omegas, against the reference.

The reference continues its period-1 branch over :data:`BRANCH_RANGE` (exact monodromies from
the variational equations, :func:`pendulab.analysis.continuation.rig.continue_rig`) and
locates the Neimark-Sacker point to 1e-6. An engine continues nothing (its finite-difference
monodromy costs 9 engine runs of one period): at each omega of :data:`OMEGAS`, which bracket
the reference's loss of stability, its orbit is found by the chord method
(:func:`pendulab.analysis.continuation.shooting.solve_orbit_chord`) from the reference's orbit
with the reference's monodromy as the fixed Jacobian (2-4 engine runs), then its monodromy by
forward differences at the step of its own noise (:class:`EnginePeriodMap`). Its loss of
stability is the root of ``rho(omega) - 1``, ``rho`` the largest multiplier modulus, by the
quadratic through the three omegas; the reference's is located the same way for the gated
comparison (so the locate's own error cancels) and by its branch for the report.

Gated metrics (entry ``continuation:<scenario>``):

- ``bif_param_error``: |engine - reference| of the cheaply located loss of stability, rad/s
  (NaN, which fails, when the engine's ``rho - 1`` has no root near the three omegas);
- ``bif_multiplier_error``: the largest distance of the engine's two leading multipliers from
  the reference's at the three omegas (dimensionless).

Informational: ``bif_param`` (the engine's located value, rad/s) and ``bif_param_reference``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["OMEGAS", "BRANCH_RANGE", "ContinuationComparison", "ReferenceBifurcation",
           "continuation_entry", "reference_comparison", "reference_bifurcation",
           "engine_bifurcation", "loss_of_stability"]

KEY = "excitation.omega"
#: three omegas (rad/s) around the reference's first loss of stability (8.20337 rad/s)
OMEGAS = (8.196, 8.2035, 8.211)
#: the reference's branch in the report (rad/s)
BRANCH_RANGE = (8.19, 8.215)
N_LEADING = 2
ORBIT_TOL = 1e-9  # chord Newton's residual per unit of 1 + |y|
#: a seed transient of this many periods (the branch is stable at the seed, 8.19 rad/s)
SEED_PERIODS = 300


def _rho(mu: np.ndarray) -> float:
    return float(np.max(np.abs(mu)))


def loss_of_stability(omegas, rho) -> float:
    """The root of ``rho - 1`` of the quadratic through ``(omegas, rho)`` nearest the middle
    omega, within one spacing of the ends; NaN without one."""
    x = np.asarray(omegas, float)
    c = np.polyfit(x - x[1], np.asarray(rho, float) - 1.0, 2)
    roots = np.roots(c) if abs(c[0]) > 1e-300 else np.array([-c[2] / c[1]])
    roots = roots[np.isreal(roots)].real + x[1]
    span = x[-1] - x[0]
    roots = roots[(roots >= x[0] - span / 2) & (roots <= x[-1] + span / 2)]
    if roots.size == 0:
        return math.nan
    return float(roots[np.argmin(np.abs(roots - x[1]))])


@dataclass
class ReferenceBifurcation:
    """The reference's side: its branch (``p``, ``rho``, ``l1`` at phase 0), the located first
    Neimark-Sacker point ``located`` (rad/s) with its multipliers, and at :data:`OMEGAS` the
    orbits, monodromies and multipliers; ``cheap``: its loss of stability by the 3-omega
    quadratic; wall time, s."""

    scenario: str
    p: np.ndarray
    rho: np.ndarray
    l1: np.ndarray
    located: float
    located_multipliers: np.ndarray
    orbits: np.ndarray
    monodromies: np.ndarray
    multipliers: np.ndarray
    cheap: float
    wall_s: float


@dataclass
class ContinuationComparison:
    """One backend against the reference (see the module docstring); ``note``: why a side is
    missing; ``runs``: the engine's one-period runs."""

    backend: str
    scenario: str
    reference: ReferenceBifurcation
    omegas: np.ndarray
    multipliers: np.ndarray  # (3, 8) complex, NaN where no orbit was found
    orbits: np.ndarray
    param: float
    wall_s: float
    runs: int = 0
    note: str = ""
    statuses: list[str] = field(default_factory=list)

    def metrics(self) -> dict[str, float]:
        ref = self.reference
        err = 0.0
        for mine, theirs in zip(self.multipliers, ref.multipliers, strict=True):
            if not np.all(np.isfinite(mine)):
                err = math.nan
                break
            err = max(err, max(float(np.min(np.abs(mine - m))) for m in theirs[:N_LEADING]))
        return {"bif_param_error": abs(self.param - ref.cheap),
                "bif_multiplier_error": err,
                "bif_param": self.param, "bif_param_reference": ref.located}


def _seed_scenario(truth):
    return truth.replace(**{"sweep.periods": SEED_PERIODS,
                            "sweep.record_from": SEED_PERIODS - 1,
                            KEY: BRANCH_RANGE[0]})


def reference_bifurcation(truth) -> ReferenceBifurcation:
    """The reference's branch, located loss of stability and orbits at :data:`OMEGAS`."""
    from pendulab.analysis.continuation import multipliers, solve_orbit
    from pendulab.analysis.continuation.rig import continue_rig
    from pendulab.analysis.continuation.rig_map import RigPeriodMap

    t0 = time.perf_counter()
    run = continue_rig(_seed_scenario(truth), KEY, *BRANCH_RANGE)
    b = run.branch
    ns = [x for x in b.bifurcations if x.kind == "neimark_sacker"]
    located = ns[0].p if ns else math.nan
    located_mu = ns[0].multipliers if ns else np.full(8, np.nan + 0j)
    rmap = RigPeriodMap(truth, KEY, rtol=run.rtol, atol=run.atol)
    orbits, monos, mus = [], [], []
    for w in OMEGAS:
        j = int(np.argmin(np.abs(b.p - w)))
        res = solve_orbit(rmap, b.y[j], w)
        orbits.append(res.y)
        monos.append(res.value.monodromy if res.value is not None else np.full((8, 8), np.nan))
        mus.append(multipliers(monos[-1]) if res.converged else np.full(8, np.nan + 0j))
    mus_arr = np.array(mus)
    cheap = loss_of_stability(OMEGAS, [_rho(m) for m in mus_arr])
    return ReferenceBifurcation(truth.full_name, b.p, np.abs(b.multipliers).max(axis=1),
                                b.y[:, 0], located, located_mu, np.array(orbits),
                                np.array(monos), mus_arr, cheap, time.perf_counter() - t0)


def engine_bifurcation(scenario, backend: str, ref: ReferenceBifurcation
                       ) -> ContinuationComparison:
    """``backend`` (at the options ``scenario`` carries) at :data:`OMEGAS` from the
    reference's orbits (see the module docstring)."""
    from pendulab.analysis.continuation import PeriodMapError, multipliers
    from pendulab.analysis.continuation.engine_map import EnginePeriodMap, engine_newton_tol
    from pendulab.analysis.continuation.shooting import solve_orbit_chord

    t0 = time.perf_counter()
    emap = EnginePeriodMap(scenario, KEY, backend)
    # orbits to 1e-9: multipliers move by |dM/dy| 1e-9, far below what the gate resolves
    tol = max(ORBIT_TOL, engine_newton_tol(emap.fd_noise))
    mus, orbits, statuses = [], [], []
    for w, y_ref, M_ref in zip(OMEGAS, ref.orbits, ref.monodromies, strict=True):
        res = solve_orbit_chord(emap.state_map, y_ref, w, M_ref, tol=tol, max_iter=20)
        statuses.append(res.status.value)
        mu = np.full(8, np.nan + 0j)
        if res.converged:
            try:
                mu = multipliers(emap.monodromy(res.y, w)[1])
            except PeriodMapError as exc:
                statuses[-1] = f"map_failed: {exc}"
        orbits.append(res.y)
        mus.append(mu)
    mus_arr = np.array(mus)
    rho = [_rho(m) if np.all(np.isfinite(m)) else math.nan for m in mus_arr]
    param = loss_of_stability(OMEGAS, rho) if all(np.isfinite(rho)) else math.nan
    bad = [f"{w}: {s}" for w, s in zip(OMEGAS, statuses, strict=True) if s != "converged"]
    return ContinuationComparison(backend, ref.scenario, ref, np.array(OMEGAS), mus_arr,
                                  np.array(orbits), param, time.perf_counter() - t0,
                                  emap.n_runs, "; ".join(bad), statuses)


def reference_comparison(ref: ReferenceBifurcation) -> ContinuationComparison:
    """The reference against itself (exactly zero errors): the gate's reference row."""
    return ContinuationComparison("reference", ref.scenario, ref, np.array(OMEGAS),
                                  ref.multipliers, ref.orbits, ref.cheap, ref.wall_s, 0, "",
                                  ["converged"] * len(OMEGAS))


def _failed(backend: str, ref: ReferenceBifurcation, note: str) -> ContinuationComparison:
    nan = np.full((len(OMEGAS), 8), np.nan + 0j)
    return ContinuationComparison(backend, ref.scenario, ref, np.array(OMEGAS), nan,
                                  np.full((len(OMEGAS), 8), np.nan), math.nan, 0.0, 0, note)


def continuation_entry(name: str, backends: list[str], phys: dict, test: dict
                       ) -> list[ContinuationComparison]:
    """Every backend of ``backends`` on scenario ``name`` with the physics overrides ``phys``,
    each engine at its accurate options with the test-only overrides ``test`` on top (the
    reference runs at the continuation's own tolerances: its row is the truth against itself,
    exactly zero)."""
    import pendulab
    from pendulab.backend import UnsupportedScenario
    from pendulab.errors import ScenarioError
    from pendulab.validation.settings import validation_overrides

    truth = pendulab.load_scenario(name, phys)
    ref = reference_bifurcation(truth)
    out = []
    for b in backends:
        if b == "reference":
            out.append(reference_comparison(ref))
            continue
        ov = validation_overrides(b, test)
        sc = truth.replace(**ov) if ov else truth
        try:
            out.append(engine_bifurcation(sc, b, ref))
        except UnsupportedScenario as exc:
            out.append(_failed(b, ref, f"unsupported: {exc}"))
        except ScenarioError:
            raise  # a bad --set value is the user's to fix (exit 2)
        except Exception as exc:  # an engine crash is a result: both gated metrics fail
            out.append(_failed(b, ref, f"failed: {type(exc).__name__}: {exc}"))
    return out
