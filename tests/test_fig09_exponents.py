"""The README's Fig. 9 table, single-omega exponents: ``pendulab lyapunov fig09_bifurcation``
at omega_62 = 8.168 (the period-1 orbit), omega_230 = 8.908, 8.80 and 8.956 (the chaotic
band), at the scenario's lyapunov tolerance (1e-9) and, where the table says so, at 1e-10 and
the diagram's 1.5e-6. Slow: about 10 s per run."""

from __future__ import annotations

import json

import pytest

from pendulab.cli import main

pytestmark = pytest.mark.slow


def _exponents(tmp_path, omega: float, rtol: float) -> dict:
    out = tmp_path / f"{omega}_{rtol}"
    assert main(["--no-progress", "lyapunov", "fig09_bifurcation",
                 "--set", f"excitation.omega={omega}", "--set", f"lyapunov.rtol={rtol}",
                 "--set", f"lyapunov.atol={rtol}", "-o", str(out)]) == 0
    return json.loads((out / "lyapunov.json").read_text())


@pytest.mark.parametrize("omega, rtol, lambda1, error, d_ky", [
    (8.168, 1e-9, -0.0165, 0.0010, 0.0),
    (8.168, 1e-10, -0.0165, 0.0010, 0.0),
    (8.168, 1.5e-6, -0.0162, 0.0011, 0.0),
    (8.908, 1.5e-6, 0.0222, 0.0057, None),
    (8.908, 1e-9, 0.0207, 0.0044, 2.22),
    (8.908, 1e-10, 0.0176, 0.0062, None),
    (8.80, 1e-9, 0.0209, 0.0052, 1.71),
    (8.956, 1e-9, 0.0321, 0.0052, 2.08),
])
def test_readme_lambda1_and_kaplan_yorke(tmp_path, omega, rtol, lambda1, error, d_ky):
    r = _exponents(tmp_path, omega, rtol)
    assert round(r["exponents"][0], 4) == lambda1
    assert round(r["error"][0], 4) == error
    if d_ky is not None:
        assert round(r["kaplan_yorke"], 2) == d_ky
