"""Contract tests: every registered backend x every simulation scenario (its quick variant),
and every backend x every capability.

Like dm_control's suite tests every registered task, these run each backend on each bundled
scenario of study kind "time_history", shortened to a fraction of a second: the same
Trajectory variables, units, statuses and provenance, or a clean UnsupportedScenario raised
before the run starts. The declared ``capabilities`` are held to what the backend does: each
capability it lacks is refused before any work, each one it claims runs. An engine that lands
is checked here without new test code (:mod:`tests.test_toy_engine` registers a fifth one).
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from capability_scenarios import REQUIRING, requiring

import pendulab
import pendulab.backend as contract
from pendulab.backend import CAPABILITIES, Backend, UnsupportedScenario, required_capabilities
from pendulab.registry import backend_names, get_backend
from pendulab.scenario import ScenarioError, list_scenarios, load_scenario
from pendulab.trajectory import UNITS, VARIABLES, is_valid_status

T_CONTRACT = 0.3  # s: the interface, not accuracy, is under test here


def _simulation_scenarios() -> list[str]:
    out = []
    for name in list_scenarios(with_variants=False):
        sc = load_scenario(name)
        if sc.study.kind in ("time_history", "family"):
            data_variants = [v for v in list_scenarios() if v.startswith(name + ":")]
            out.append(f"{name}:quick" if f"{name}:quick" in data_variants else name)
    return out


SCENARIOS = _simulation_scenarios()
BACKENDS = backend_names()


def _pairs(lacking: bool) -> list[tuple[str, str]]:
    return [(b, c) for b in BACKENDS for c in sorted(CAPABILITIES)
            if (c in get_backend(b).capabilities) != lacking]


def test_every_capability_has_a_scenario_requiring_it():
    assert set(REQUIRING) == CAPABILITIES
    for cap in CAPABILITIES:
        assert cap in required_capabilities(requiring(cap)), cap


@pytest.mark.parametrize("backend", BACKENDS)
def test_capabilities_are_known(backend):
    assert get_backend(backend).capabilities <= CAPABILITIES


@pytest.mark.parametrize(("backend", "capability"), _pairs(lacking=True))
def test_lacking_capability_is_refused_before_any_work(backend, capability, monkeypatch):
    b = get_backend(backend)
    sc = requiring(capability)

    def no_work(*args, **kwargs):
        raise AssertionError(f"{backend} started work on a scenario requiring {capability}")

    # output times come right after the checks in every backend: making them fails the test
    monkeypatch.setattr(contract, "output_times", no_work)
    module = sys.modules[type(b).__module__]
    if hasattr(module, "output_times"):
        monkeypatch.setattr(module, "output_times", no_work)
    with pytest.raises(UnsupportedScenario, match="scenario key '") as exc:
        b.simulate(sc)
    # one refusal per missing capability; the first is raised
    refused = [str(e) for e in contract.refusals(sc, backend, b.capabilities)]
    assert any(f"capability '{capability}'" in r for r in refused)
    assert str(exc.value) == refused[0]


@pytest.mark.parametrize(("backend", "capability"), _pairs(lacking=False))
def test_claimed_capability_runs(backend, capability):
    sc = requiring(capability)
    ds = get_backend(backend).simulate(sc)
    assert ds.attrs["status"] == "completed", ds.attrs["status"]
    assert ds["time"].values[-1] == pytest.approx(sc.simulation.t_end)
    assert np.all(np.isfinite(ds["l1"].values)) and np.all(np.isfinite(ds["energy"].values))


def test_registry_lists_the_four_backends():
    assert {"reference", "mujoco", "exudyn", "pymunk"} <= set(BACKENDS)


@pytest.mark.parametrize("backend", BACKENDS)
def test_backend_satisfies_protocol(backend):
    b = get_backend(backend)
    assert isinstance(b, Backend)
    assert b.name == backend
    assert isinstance(b.capabilities, frozenset) and b.capabilities
    # the class attributes validation reads: accurate options are valid options, the
    # refinement knob is one of them
    assert set(b.ACCURATE_OPTIONS) <= set(b.OPTIONS)
    sc = load_scenario("engine_agreement:quick", overrides={
        f"backends.{backend}.{k}": v for k, v in b.ACCURATE_OPTIONS.items()})
    opts = b.check(sc)
    assert all(opts[k] == v for k, v in b.ACCURATE_OPTIONS.items())
    assert b.TIMESTEP_OPTION is None or b.TIMESTEP_OPTION in b.OPTIONS
    assert list(b.TIMESTEPS) == sorted(b.TIMESTEPS, reverse=True)


@pytest.fixture(scope="module")
def reference_runs():
    return {}


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_contract(backend, scenario, reference_runs):
    sc = load_scenario(scenario)
    t_end = min(sc.simulation.t_end, sc.simulation.t_start + T_CONTRACT)
    sc = sc.replace(**{"simulation.t_end": t_end})
    b = get_backend(backend)
    try:
        ds = b.simulate(sc)
    except UnsupportedScenario as exc:
        # a refusal names a scenario key, and only what the backend lacks is refused
        assert "scenario key '" in str(exc)
        assert required_capabilities(sc) - b.capabilities
        return
    assert required_capabilities(sc) <= b.capabilities
    t = ds["time"].values
    assert t[0] == pytest.approx(sc.simulation.t_start)
    assert np.all(np.diff(t) > 0)
    for v in VARIABLES:
        assert v in ds, f"{backend} misses {v}"
        assert ds[v].dims == ("time",)
        assert ds[v].attrs.get("units") == UNITS[v], f"{backend}: units of {v}"
    assert ds["slack"].dtype == bool
    for key in ("backend", "engine_version", "scenario", "scenario_hash", "pendulab_version",
                "wall_time", "status"):
        assert key in ds.attrs, f"{backend} misses attribute {key}"
    assert ds.attrs["backend"] == backend
    assert ds.attrs["scenario_hash"] == sc.hash
    assert is_valid_status(ds.attrs["status"])
    if ds.attrs["status"] == "completed":
        assert t[-1] == pytest.approx(t_end)
        for v in ("l1", "phi1", "X0", "x1", "y1", "yM", "energy", "tension"):
            assert np.all(np.isfinite(ds[v].values)), f"{backend}: {v} not finite"
    # the same rig in the same coordinates: engines start where the reference starts
    ref = reference_runs.get(scenario)
    if ref is None:
        ref = reference_runs[scenario] = pendulab.simulate(sc, backend="reference")
    for v in ("l1", "l2", "phi1", "phi2", "X0", "xM", "yM", "x1", "y1", "x2", "y2"):
        # (engines with an elastic cable start pre-stretched by T L / EA ~ 1e-6 m)
        assert ds[v].values[0] == pytest.approx(ref[v].values[0], abs=1e-5), (backend, v)
    # and stay close over the short contract horizon (a loose check: accuracy is elsewhere)
    n = min(len(ds["time"]), len(ref["time"]))
    assert np.max(np.abs(ds["l1"].values[:n] - ref["l1"].values[:n])) < 5e-3


@pytest.mark.parametrize("backend", BACKENDS)
def test_unknown_engine_option_is_a_named_error(backend):
    sc = load_scenario("engine_agreement:quick",
                       overrides={f"backends.{backend}.no_such_option": 1.0})
    with pytest.raises(ScenarioError, match=f"backends.{backend}.no_such_option"):
        get_backend(backend).simulate(sc)


@pytest.mark.parametrize("backend", BACKENDS)
def test_explicit_t_eval_is_honoured(backend):
    sc = load_scenario("engine_agreement:quick", overrides={"simulation.t_end": 0.2})
    t = np.array([0.0, 0.05, 0.1, 0.2])
    ds = get_backend(backend).simulate(sc, t_eval=t)
    np.testing.assert_allclose(ds["time"].values, t, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_initial_state_argument(backend):
    sc = load_scenario("engine_agreement:quick", overrides={"simulation.t_end": 0.1})
    y0 = np.array(sc.initial_state())
    y0[2] = 0.2
    ds = get_backend(backend).simulate(sc, initial_state=y0)
    assert ds["phi1"].values[0] == pytest.approx(0.2, abs=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_read_only_t_eval(backend):
    """``t_eval=traj.time.values`` (a read-only array) is accepted and left untouched."""
    sc = load_scenario("engine_agreement:quick", overrides={"simulation.t_end": 0.1})
    t = pendulab.simulate(sc, backend="reference")["time"].values
    t.flags.writeable = False
    ds = get_backend(backend).simulate(sc, t_eval=t)
    np.testing.assert_array_equal(ds["time"].values, t)


def test_friction_none_with_bearing_damping_is_a_named_error():
    """One meaning on every backend: 'none' carries no viscous bearing term either."""
    with pytest.raises(ScenarioError, match=r"friction\.d.*coulomb_viscous"):
        load_scenario("conservative", {"friction.d": [1.0, 1.0]})
    sc = load_scenario("conservative", {"friction.model": "coulomb_viscous",
                                        "friction.d": [1.0, 1.0], "simulation.t_end": 0.2})
    ref = pendulab.simulate(sc, backend="reference")
    eng = pendulab.simulate(sc, backend="pymunk")
    assert np.max(np.abs(eng["l1"].values - ref["l1"].values)) < 1e-4


def test_unknown_backend_is_a_named_error():
    with pytest.raises(ScenarioError, match="backend 'chrono'"):
        pendulab.simulate("conservative:quick", backend="chrono")
