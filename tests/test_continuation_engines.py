"""Continuation on a multibody engine: the finite-difference monodromy against its own step
study, and ``pendulab continuation --backend mujoco`` end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("mujoco")

COARSE = {"backends.mujoco.timestep": 1e-3}  # 10x cheaper runs, for the plumbing tests


def _reference_orbit(sc, omega: float) -> np.ndarray:
    from pendulab.analysis.continuation import solve_orbit
    from pendulab.analysis.continuation.rig_map import RigPeriodMap
    from pendulab.analysis.stroboscopic import stroboscopic_map

    seeded = sc.replace(**{"excitation.omega": omega})
    start = stroboscopic_map(seeded, periods=300, record_from=299).y_final
    orbit = solve_orbit(RigPeriodMap(sc, "excitation.omega"), start, omega)
    assert orbit.converged
    return orbit.y


def test_engine_multipliers_are_stable_across_difference_steps():
    # MuJoCo at its accurate options on the reference's orbit at omega = 8.2 rad/s: the
    # leading multipliers at h/10, h and 10 h (h from the engine's measured noise) agree
    from pendulab.analysis.continuation.engine_map import monodromy_step_study
    from pendulab.scenario import load_scenario
    from pendulab.validation.settings import validation_overrides

    sc = load_scenario("fig09_bifurcation:quick")
    y = _reference_orbit(sc, 8.2)
    study = monodromy_step_study(sc.replace(**validation_overrides("mujoco")),
                                 "excitation.omega", "mujoco", y, 8.2)
    assert study.scales == (0.1, 1.0, 10.0) and study.multipliers.shape == (3, 8)
    assert study.stable_within(STEP_STUDY_TOL), study.spread
    # and the engine's leading pair is the reference's Neimark-Sacker pair, next to |mu| = 1
    lead = study.multipliers[1][0]
    assert abs(abs(lead) - 0.995) < 2e-3 and lead.imag != 0.0


STEP_STUDY_TOL = 1e-4


def test_engine_period_map_failures_are_statuses():
    from pendulab.analysis.continuation import NewtonStatus, solve_orbit
    from pendulab.analysis.continuation.engine_map import EnginePeriodMap
    from pendulab.scenario import load_scenario

    sc = load_scenario("fig09_bifurcation:quick").replace(**COARSE)
    emap = EnginePeriodMap(sc, "excitation.omega", "mujoco")
    # omega <= 0 is outside the key's domain: the map fails, Newton reports it
    res = solve_orbit(emap, np.zeros(8), -1.0)
    assert res.status is NewtonStatus.MAP_FAILED and not res.converged


def test_continuation_cli_on_mujoco(tmp_path):
    import xarray as xr

    from pendulab.cli import main

    out = tmp_path / "m"
    argv = ["--no-progress", "continuation", "fig09_bifurcation:quick", "--backend", "mujoco",
            "--param", "excitation.omega", "--range", "8.2:8.201", "--workers", "1", "-o", str(out)]
    assert main(argv) == 0
    ds = xr.load_dataset(out / "branch.nc", engine="h5netcdf")
    p = ds["param"].values
    assert p[0] == pytest.approx(8.2) and p[-1] == pytest.approx(8.201) and p.size >= 2
    assert ds.attrs["status"] == "completed" and ds.attrs["backend"] == "mujoco"
    mu = ds["multiplier_real"].values + 1j * ds["multiplier_imag"].values
    # stable, the leading pair complex and just below 1: the reference's is 0.99534 at 8.2,
    # MuJoCo's (accurate options) 0.99482 (tests/test_validation_continuation.py gates it)
    assert ds["stable"].values.all() and np.all(np.abs(mu[:, 0]) < 1.0)
    assert np.all(np.abs(mu[:, 0]) > 0.99) and np.all(mu[:, 0].imag != 0.0)
    assert json.loads((out / "bifurcations.json").read_text()) == []
    assert (out / "continuation.png").stat().st_size > 0
