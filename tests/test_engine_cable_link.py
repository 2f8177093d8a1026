"""Engines with the cable link: on engine_agreement with rig.connection = "cable" (the link
stays taut over the 5 s, so the reference's rigid link and the engines' tension-only ropes
describe the same motion), every engine at its accurate options is within 2e-5 m of the
reference (docs/engines.md, "The cable link")."""

from __future__ import annotations

import pytest

import pendulab
from pendulab.trajectory import position_error
from pendulab.validation.convergence import accurate_options

CABLE_LINK = {"rig.connection": "cable"}


@pytest.fixture(scope="module")
def reference():
    return pendulab.simulate(pendulab.load_scenario("engine_agreement", CABLE_LINK),
                             backend="reference")


@pytest.mark.parametrize("engine", ["mujoco", "exudyn", "pymunk"])
def test_cable_link_agrees_with_reference(engine, reference):
    pytest.importorskip(engine)
    sc = pendulab.load_scenario("engine_agreement", {
        **CABLE_LINK,
        **{f"backends.{engine}.{k}": v for k, v in accurate_options(engine).items()}})
    ds = pendulab.simulate(sc, backend=engine)
    assert ds.attrs["status"] == "completed"
    # taut throughout: the rope's length never falls short of l20 by more than 1e-8 m
    assert float(ds.l2.min()) > -1e-8
    err = position_error(ds, reference)
    assert err < 2e-5, f"{engine}: largest position error {err:.3g} m"
