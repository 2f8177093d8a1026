"""The twelve Table 1 scenarios: they load, carry the paper's parameters, run their quick
variant on the reference backend and write their plots with ``pendulab run``."""

from __future__ import annotations

import math

import pytest

import pendulab

CASES = [(n, amp, T, "cable" if n <= 6 else "spring", n % 2 == 0)
         for n, (amp, T) in enumerate([(13, 0.65), (13, 0.65), (18, 0.41), (18, 0.41),
                                       (23, 0.40), (23, 0.40)] * 2, start=1)]


@pytest.mark.parametrize("n, amp, period, connection, coils", CASES)
def test_case_parameters(n, amp, period, connection, coils):
    sc = pendulab.load_scenario(f"table1/case{n:02d}")
    assert {"paper", "table1"} <= set(sc.tags)
    assert sc.excitation.f0 == pytest.approx(amp * 1e-3)
    assert 2 * math.pi / sc.excitation.omega == pytest.approx(period)
    assert sc.rig.connection == connection
    assert sc.coils.enabled is coils
    # coils centred where M hangs at t = 0
    yM0 = sc.rig.Ln - sc.rig.s - 0.0 - sc.initial.l1
    assert sc.coils.center == pytest.approx(yM0)
    assert pendulab.load_scenario(f"table1/case{n:02d}:quick").simulation.t_end <= 2.0


@pytest.mark.parametrize("n", [1, 2, 5, 8, 11, 12])
def test_quick_variant_runs_and_writes_plots(n, tmp_path):
    from pendulab.cli import main

    assert main(["run", f"table1/case{n:02d}:quick", "-o", str(tmp_path)]) == 0
    for name in ("time_histories.png", "phase_planes.png", "trajectory.nc"):
        assert (tmp_path / name).stat().st_size > 1000


@pytest.mark.parametrize("n", range(1, 13))
def test_every_quick_case_completes_or_ends_with_a_status(n):
    ds = pendulab.simulate(pendulab.load_scenario(f"table1/case{n:02d}:quick"))
    assert ds.attrs["status"] in ("completed", "l1_lower_bound", "l1_upper_bound")
    if ds.attrs["status"] == "completed":
        assert ds["time"].values[-1] == pytest.approx(2.0)


def test_coils_push_m_up_with_the_qcf_force():
    ds = pendulab.simulate(pendulab.load_scenario("table1/case08:quick"))
    assert ds["F_em"].values[0] == pytest.approx(15.0, rel=0.05)
    off = pendulab.simulate(pendulab.load_scenario("table1/case07:quick"))
    assert abs(off["F_em"].values).max() == 0.0
