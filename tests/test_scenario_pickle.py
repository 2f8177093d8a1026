"""Scenarios pickle (worker processes and dask workers get the scenario, never its file) and
sweep contexts are identified by the scenario's content, not by its path."""

from __future__ import annotations

import pickle
import shutil
import subprocess
import sys
import types

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pendulab.analysis.orbit_diagram import OrbitContext, orbit_chains, orbit_point
from pendulab.analysis.sweep import collect, hash_context, run_sweep
from pendulab.scenario import Study, list_scenarios, load_scenario, scenario_dir


@pytest.mark.parametrize("name", list_scenarios())
def test_every_bundled_scenario_round_trips_through_pickle(name):
    sc = load_scenario(name)
    back = pickle.loads(pickle.dumps(sc))
    assert back == sc and back.hash == sc.hash and back.source == sc.source
    # the read-only sections stay read-only
    assert isinstance(back.backends, types.MappingProxyType)
    assert all(isinstance(v, types.MappingProxyType) for v in back.backends.values())
    assert isinstance(back.study.options, types.MappingProxyType)


def test_a_section_with_a_read_only_table_pickles_on_its_own():
    study = load_scenario("fig08_friction").study
    assert pickle.loads(pickle.dumps(study)) == study
    assert pickle.loads(pickle.dumps(Study())) == Study()


@given(omega=st.floats(0.5, 20.0), mass=st.floats(0.5, 3.0),
       timestep=st.floats(1e-5, 1e-2), tags=st.lists(st.text("abc", min_size=1), max_size=3))
def test_overridden_scenarios_round_trip(omega, mass, timestep, tags):
    sc = load_scenario("engine_agreement", {"excitation.omega": omega, "rig.M": mass,
                                            "backends.mujoco.timestep": timestep,
                                            "tags": tags})
    back = pickle.loads(pickle.dumps(sc))
    assert back == sc and back.hash == sc.hash


def _copied_scenario(tmp_path, name: str = "fig09_bifurcation"):
    path = tmp_path / "mine" / f"{name}.toml"
    path.parent.mkdir()
    shutil.copy(scenario_dir() / f"{name}.toml", path)
    return path


def test_unpickled_in_another_process_after_the_file_is_gone(tmp_path):
    path = _copied_scenario(tmp_path)
    sc = load_scenario(path, {"simulation.t_end": 0.5})
    blob = tmp_path / "sc.pickle"
    blob.write_bytes(pickle.dumps(sc))
    shutil.rmtree(path.parent)
    code = ("import pickle, sys, pendulab\n"
            "sc = pickle.loads(open(sys.argv[1], 'rb').read())\n"
            "traj = pendulab.simulate(sc)\n"
            "print(traj.attrs['status'], repr(float(traj['l1'].values[-1])))\n")
    r = subprocess.run([sys.executable, "-c", code, str(blob)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    import pendulab

    here = pendulab.simulate(sc)
    assert r.stdout.split() == ["completed", repr(float(here["l1"].values[-1]))]


def test_process_workers_never_read_the_scenario_file(tmp_path):
    path = _copied_scenario(tmp_path)
    sc = load_scenario(f"{path}:quick", {"sweep.periods": 20, "sweep.record_from": 15})
    shutil.rmtree(path.parent)  # the workers only have the pickled scenario
    chains = orbit_chains("excitation.omega", [8.2, 8.5], continuation=False)
    run_sweep(orbit_point, chains, tmp_path / "local", context=OrbitContext(sc),
              executor="local", n_workers=2, progress=False)
    run_sweep(orbit_point, chains, tmp_path / "serial", context=OrbitContext(sc),
              executor="serial", progress=False)
    a, b = collect(tmp_path / "local"), collect(tmp_path / "serial")
    assert list(a["status"].values) == ["completed", "completed"]
    np.testing.assert_array_equal(a["state"].values, b["state"].values)


def test_context_hash_is_the_scenario_content_not_its_path(tmp_path):
    bundled = OrbitContext(load_scenario("fig09_bifurcation"))
    copied = OrbitContext(load_scenario(_copied_scenario(tmp_path)))
    assert bundled.scenario.source != copied.scenario.source
    assert hash_context(bundled) == hash_context(copied) == bundled.content_hash
    assert hash_context(OrbitContext(bundled.scenario.replace(**{"rig.M": 1.2}))) != (
        hash_context(bundled))
    assert hash_context(OrbitContext(bundled.scenario, lyapunov=2)) != hash_context(bundled)
