"""The bifurcation-agreement gate: the cheap locate against a known quadratic, and MuJoCo at a
coarse timestep (1e-3 s) moving the Fig. 9 rig's loss of stability beyond its baseline."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pendulab.validation.continuation_agreement import OMEGAS, loss_of_stability


def test_loss_of_stability_is_the_root_of_the_quadratic_nearest_the_middle():
    x = np.array(OMEGAS)
    root = 8.2041
    rho = 1.0 + 1.4 * (x - root) - 3.0 * (x - root) ** 2
    assert loss_of_stability(x, rho) == pytest.approx(root, abs=1e-12)
    assert math.isnan(loss_of_stability(x, 0.5 + 0.0 * x + 1e-3 * (x - 8.2) ** 2))


def test_coarse_mujoco_fails_the_bifurcation_gate(tmp_path):
    pytest.importorskip("mujoco")
    from pendulab.validation import baselines as B
    from pendulab.validation.report import write_report
    from pendulab.validation.suite import run_validation

    entry = "continuation:fig09_bifurcation"
    res = run_validation([entry], "reference,mujoco", {"backends.mujoco.timestep": 1e-3},
                         verbose=False)
    measured = res.measured()
    assert measured[("reference", entry)]["bif_param_error"] == 0.0
    ref = res.continuation[0].reference
    # the reference's located loss of stability is the README's Neimark-Sacker point
    assert ref.located == pytest.approx(8.20337, abs=1e-5)
    assert ref.cheap == pytest.approx(ref.located, abs=5e-5)
    regs = B.check(measured, B.load_baselines())
    regressed = {(r.backend, r.scenario, r.metric) for r in regs}
    assert ("mujoco", entry, "bif_param_error") in regressed
    assert not any(r.backend == "reference" for r in regs)
    page = write_report(res, tmp_path / "report.html").read_text()
    assert "Bifurcation agreement" in page and "leading multiplier at" in page


@pytest.mark.slow
def test_engine_losses_of_stability_stated_in_the_readme():
    """The README: each engine at its accurate options puts the Fig. 9 rig's first loss of
    stability at (rad/s) MuJoCo 8.20356, Exudyn 8.20175, pymunk 8.20342, the reference at
    8.20337 (8.20338 by the same 3-omega locate)."""
    from pendulab.registry import backend_names
    from pendulab.validation.continuation_agreement import continuation_entry

    stated = {"mujoco": 8.20356, "exudyn": 8.20175, "pymunk": 8.20342}
    engines = [b for b in stated if b in backend_names()]
    out = {c.backend: c for c in continuation_entry("fig09_bifurcation", engines, {}, {})}
    ref = next(iter(out.values())).reference
    assert ref.located == pytest.approx(8.20337, abs=1e-5)
    assert ref.cheap == pytest.approx(8.20338, abs=1e-5)
    for b in engines:
        assert out[b].param == pytest.approx(stated[b], abs=1e-5), b
