"""MuJoCo's native control callback: the same forces as the Python one, to the bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import pendulab

mujoco = pytest.importorskip("mujoco")

from pendulab.backends.mujoco.backend import prepare  # noqa: E402
from pendulab.backends.mujoco.data_layout import data_layout  # noqa: E402
from pendulab.backends.mujoco.native_control import control_callback  # noqa: E402


def _stepped(run, callback, steps: int) -> tuple[np.ndarray, np.ndarray]:
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(callback)
    try:
        mujoco.mj_forward(run.model, run.data)
        mujoco.mj_step(run.model, run.data, steps)
    finally:
        mujoco.set_mjcb_control(previous)
    d = run.data
    return np.concatenate([d.qpos, d.qvel, d.qfrc_applied]), run.forces.out.copy()


@pytest.mark.parametrize("name", ["engine_agreement:friction_solenoid", "fig09_bifurcation"])
def test_native_callback_equals_python_callback(name):
    # friction_solenoid: solenoid + quasi-static normal tension; fig09: the dynamic normal
    # tension, which reads M's acceleration of the previous stage
    sc = pendulab.load_scenario(name)
    native_run, python_run = prepare(sc, physics_only=True), prepare(sc, physics_only=True)
    assert native_run.callback is control_callback()
    native, native_out = _stepped(native_run, native_run.callback, 2000)
    python, python_out = _stepped(python_run, python_run.forces, 2000)
    assert np.array_equal(native, python)
    assert np.array_equal(native_out, python_out)
    assert native_out[1] != 0.0  # the friction jump was applied
    assert (native_out[0] != 0.0) == sc.coils.enabled


def test_layout_is_checked_on_the_run_data():
    sc = pendulab.load_scenario("fig09_bifurcation")
    run = prepare(sc, physics_only=True)
    layout = data_layout()
    layout.check(run.model, run.data)
    with pytest.raises(RuntimeError, match="qvel"):
        dataclasses.replace(layout, qvel=layout.qpos).check(run.model, run.data)
    with pytest.raises(RuntimeError, match="nuserdata"):
        dataclasses.replace(layout, nuserdata=layout.nuserdata + 4).check(run.model, run.data)


def test_native_callback_leaves_other_models_alone():
    # installed while a model without pendulab's userdata block steps: no force, no crash
    m = mujoco.MjModel.from_xml_string(
        '<mujoco><size nuserdata="2"/><worldbody><body><joint type="slide"/>'
        '<geom size="0.1" mass="1"/></body></worldbody></mujoco>')
    d = mujoco.MjData(m)
    d.qvel[0] = 1.0
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(control_callback())
    try:
        mujoco.mj_step(m, d, 10)
    finally:
        mujoco.set_mjcb_control(previous)
    assert d.qfrc_applied[0] == 0.0 and d.userdata.tolist() == [0.0, 0.0]
