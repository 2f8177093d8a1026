"""Agreement metrics of one Trajectory against the reference Trajectory (SI units).

Every metric is a plain float keyed by name, so that baselines, tables and the report handle
them alike. Names and units:

- ``pos_max`` (m): largest world-position error of M, m1, m2 over the horizon,
  ``max_t max(|rM - rM_ref|, |r1 - r1_ref|, |r2 - r2_ref|)`` (Euclidean per body): the
  engines' acceptance metric. ``pos_rms`` (m): RMS over samples of that per-sample maximum.
- ``pos_max_<body>``, ``pos_rms_<body>`` (m) for body M, m1, m2.
- ``<q>_max``, ``<q>_rms`` for each generalized coordinate q = l1, l2 (m), phi1, phi2 (rad).
- ``cable_drift`` (m): largest ``|L - Ln|`` of the cable length L rebuilt from the world
  positions (M -> O1 -> O2 -> m1) over the samples where the cable is taut.
- ``tension_max``, ``tension_rms`` (N): error of the cable tension at M.
- ``energy_max`` (J): largest ``|E - E_ref|`` of the mechanical energy. The reference keeps the
  energy balance ``E(t) - E(0) = work of the slider and solenoid - dissipation`` to its
  integration tolerance, so the difference is the engine's energy-balance error.
- ``t_exceed`` (s): first time (from the start of the run) the position error exceeds
  ``threshold``; the whole horizon if it never does (higher is better).
- ``coverage`` (-): fraction of the horizon's reference samples the run also has (1 unless it
  stopped early; higher is better). ``status_match`` (-): 1 if the run's status equals the
  reference's, else 0 (higher is better).
- ``pos_max_run`` (m): ``pos_max`` over the whole run, for information past the horizon.
- ``wall_time`` (s): the run's own wall time (informational, never gated).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BODIES", "COORDS", "HIGHER_IS_BETTER", "INFORMATIONAL", "UNITS", "compare",
           "cable_length", "position_error", "aligned"]

BODIES = {"M": ("xM", "yM"), "m1": ("x1", "y1"), "m2": ("x2", "y2")}
COORDS = ("l1", "l2", "phi1", "phi2")
HIGHER_IS_BETTER = frozenset({"t_exceed", "coverage", "status_match"})
INFORMATIONAL = frozenset({"wall_time", "pos_max_run"})
DEFAULT_THRESHOLD = 1e-3  # m: the engines' accuracy target on world positions

UNITS = {"pos_max": "m", "pos_rms": "m", "cable_drift": "m", "tension_max": "N",
         "tension_rms": "N", "energy_max": "J", "t_exceed": "s", "coverage": "-",
         "status_match": "-", "pos_max_run": "m", "wall_time": "s",
         **{f"pos_{s}_{b}": "m" for s in ("max", "rms") for b in BODIES},
         **{f"{q}_{s}": ("m" if q.startswith("l") else "rad")
            for q in COORDS for s in ("max", "rms")}}


def aligned(traj, ref, t_end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Index arrays (into ``traj`` and ``ref``) of the samples both have at the same time,
    up to ``t_end`` (s). Times match to 1e-9 s (engines resample onto the reference grid)."""
    tt, tr = traj.time.values, ref.time.values
    if t_end is not None:
        tr_sel = np.nonzero(tr <= t_end + 1e-9)[0]
    else:
        tr_sel = np.arange(tr.size)
    if tt.size == 0 or tr_sel.size == 0:
        return np.zeros(0, int), np.zeros(0, int)
    j = np.clip(np.searchsorted(tt, tr[tr_sel]), 0, tt.size - 1)
    jm = np.clip(j - 1, 0, tt.size - 1)
    j = np.where(np.abs(tt[jm] - tr[tr_sel]) < np.abs(tt[j] - tr[tr_sel]), jm, j)
    ok = np.abs(tt[j] - tr[tr_sel]) <= 1e-9 * max(1.0, float(np.max(np.abs(tr))))
    return j[ok], tr_sel[ok]


def position_error(traj, ref, it: np.ndarray, ir: np.ndarray) -> dict[str, np.ndarray]:
    """Per-body Euclidean world-position error (m) on aligned samples."""
    out = {}
    for body, (kx, ky) in BODIES.items():
        out[body] = np.hypot(traj[kx].values[it] - ref[kx].values[ir],
                             traj[ky].values[it] - ref[ky].values[ir])
    return out


def cable_length(traj, s: float) -> np.ndarray:
    """Cable length (m) M -> O1 -> O2 -> m1 rebuilt from the world positions (model frame)."""
    x0 = traj["X0"].values
    return (np.hypot(traj["xM"].values + s, traj["yM"].values) + (x0 + s)
            + np.hypot(traj["x1"].values - x0, traj["y1"].values))


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


def _max(x: np.ndarray) -> float:
    if x.size == 0:
        return math.nan
    # a NaN (diverged sample) must count as the worst error, not vanish in np.max
    return math.inf if not np.all(np.isfinite(x)) else float(np.max(x))


def compare(traj, ref, scenario, *, horizon: float | None = None,
            threshold: float = DEFAULT_THRESHOLD) -> dict[str, float]:
    """All metrics (see the module docstring) of ``traj`` against ``ref`` up to ``horizon``
    (absolute time, s; None: the whole reference run)."""
    t0 = float(ref.time.values[0])
    it, ir = aligned(traj, ref, horizon)
    n_ref = int(np.count_nonzero(ref.time.values <= (horizon if horizon is not None
                                                     else np.inf) + 1e-9))
    m: dict[str, float] = {}
    perr = position_error(traj, ref, it, ir)
    worst = np.max(np.vstack(list(perr.values())), axis=0) if it.size else np.zeros(0)
    m["pos_max"] = _max(worst)
    m["pos_rms"] = _rms(worst)
    for body, e in perr.items():
        m[f"pos_max_{body}"] = _max(e)
        m[f"pos_rms_{body}"] = _rms(e)
    for q in COORDS:
        e = np.abs(traj[q].values[it] - ref[q].values[ir])
        m[f"{q}_max"] = _max(e)
        m[f"{q}_rms"] = _rms(e)
    slack = traj["slack"].values[it].astype(bool) if "slack" in traj else np.zeros(it.size, bool)
    taut = ~slack
    drift = np.abs(cable_length(traj, scenario.rig.s)[it] - scenario.rig.Ln)
    m["cable_drift"] = _max(drift[taut]) if taut.any() else 0.0
    e = np.abs(traj["tension"].values[it] - ref["tension"].values[ir])
    m["tension_max"] = _max(e)
    m["tension_rms"] = _rms(e)
    m["energy_max"] = _max(np.abs(traj["energy"].values[it] - ref["energy"].values[ir]))
    t_h = float(ref.time.values[ir[-1]]) if ir.size else t0
    over = np.nonzero(~(worst <= threshold))[0]
    m["t_exceed"] = (float(ref.time.values[ir[over[0]]]) - t0) if over.size else t_h - t0
    m["coverage"] = it.size / n_ref if n_ref else 0.0
    m["status_match"] = float(traj.attrs.get("status") == ref.attrs.get("status"))
    if horizon is not None:
        ia, ib = aligned(traj, ref, None)
        pa = position_error(traj, ref, ia, ib)
        m["pos_max_run"] = _max(np.max(np.vstack(list(pa.values())), axis=0)) if ia.size \
            else math.nan
    else:
        m["pos_max_run"] = m["pos_max"]
    m["wall_time"] = float(traj.attrs.get("wall_time", math.nan))
    return m


def error_in_time(traj, ref) -> tuple[np.ndarray, np.ndarray]:
    """(time (s), largest body position error (m)) on the aligned samples, for plots."""
    it, ir = aligned(traj, ref, None)
    perr = position_error(traj, ref, it, ir)
    worst = np.max(np.vstack(list(perr.values())), axis=0) if it.size else np.zeros(0)
    return ref.time.values[ir], worst
