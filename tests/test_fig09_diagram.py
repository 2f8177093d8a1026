"""The README's Fig. 9 table, from the whole diagram: ``pendulab sweep fig09_bifurcation`` (the
up and the down pass, 250 omegas x 8000 periods each, about 75 s on 2 cores), then the rows'
numbers read back from its orbit_diagram.nc. Slow."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from pendulab.cli import main

pytestmark = pytest.mark.slow

UP, DOWN = 0, 1


@pytest.fixture(scope="module")
def diagram(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig09")
    assert main(["--no-progress", "sweep", "fig09_bifurcation", "-o", str(out)]) == 0
    return xr.load_dataset(out / "orbit_diagram.nc")


def _chain(ds, chain: int):
    sel = np.asarray(ds["chain"].values) == chain
    om = np.asarray(ds["excitation_omega"].values)[sel]
    order = np.argsort(om)
    return {k: np.asarray(ds[k].values)[sel][order]
            for k in ("excitation_omega", "period", "gap", "t_final", "l1")}


def test_the_bound_below_8_0056(diagram):
    for chain in (UP, DOWN):
        c = _chain(diagram, chain)
        gap = c["gap"].astype(bool)
        assert gap.sum() == 24 and c["excitation_omega"][gap].max() == pytest.approx(8.0012,
                                                                                    abs=1e-4)
    up, down = _chain(diagram, UP), _chain(diagram, DOWN)
    assert round(up["t_final"][0], 1) == 42.8 and round(up["t_final"][23], 1) == 168.8
    assert round(down["t_final"][23], 1) == 54.3
    assert 11.0 <= down["t_final"][:23].min() and down["t_final"][:23].max() <= 38.0


def test_period_one_and_the_windows(diagram):
    for chain, last, again in ((UP, 8.208, set()), (DOWN, 8.199, {8.221})):
        c = _chain(diagram, chain)
        om, per = c["excitation_omega"], c["period"]
        off = ~c["gap"].astype(bool)
        first = om[off].min()
        assert first == pytest.approx(8.0056, abs=1e-4)
        # period 1 at every omega from the first one off the bound up to `last`, then only at
        # `again` (the down pass meets the orbit's stability bubble from 8.2194)
        run = np.argmax((per != 1) & off & (om > first))
        assert om[run - 1] == pytest.approx(last, abs=1e-3)
        assert {round(float(o), 3) for o in om[run:][per[run:] == 1]} == again
        windows = {round(float(o), 3): int(p) for o, p in zip(om, per) if p > 1}
        assert windows[8.446] == 16 and windows[8.754] == 19 and windows[8.82] == 20
        assert {p for o, p in windows.items() if 8.55 <= o <= 8.67} == {17, 18}
        assert {p for o, p in windows.items() if 8.2 < o < 8.25} <= set(range(15, 32))
    down = _chain(diagram, DOWN)
    assert {round(float(o), 2) for o in down["excitation_omega"][down["period"] == 21]} == {8.93}


def test_the_thin_stretch_and_the_band(diagram):
    for chain in (UP, DOWN):
        c = _chain(diagram, chain)
        om, l1, per = c["excitation_omega"], c["l1"], c["period"]
        distinct = np.array([np.unique(np.round(v[np.isfinite(v)] * 1000)).size for v in l1])
        thin = (om > 8.814) & (om < 8.870)
        around = ((om > 8.778) & (om < 8.813)) | ((om > 8.875) & (om < 8.90))
        assert distinct[thin].min() >= 82 and distinct[thin].max() <= 284
        assert distinct[around].min() >= 493
        band = (om > 8.82) & (per <= 0) & ~c["gap"].astype(bool)
        spread = np.nanmax(l1[band], axis=1) - np.nanmin(l1[band], axis=1)
        assert 1.25 <= spread.min() and spread.max() <= 1.80
