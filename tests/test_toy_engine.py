"""A fifth engine is one module and one entry point: the toy engine of ``tests/plugins``
installed as a distribution in a temporary directory, then listed by the registry, held to
the contract and picked up by ``pendulab validate``."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import test_backend_contract as contract_tests
from capability_scenarios import REQUIRING, requiring

import pendulab
from pendulab.backend import EngineBackend, UnsupportedScenario, required_capabilities
from pendulab.registry import backend_names, get_backend

PLUGIN = Path(__file__).with_name("plugins") / "toy_engine.py"


def _install(root: Path) -> Path:
    """A ``toy_engine`` distribution (module + dist-info with its entry point) under root."""
    shutil.copy(PLUGIN, root / "toy_engine.py")
    info = root / "toy_engine-0.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy_engine\nVersion: 0.0\n")
    (info / "entry_points.txt").write_text("[pendulab.backends]\ntoy = toy_engine:ToyBackend\n")
    return root


@pytest.fixture(scope="module")
def toy_path(tmp_path_factory):
    root = _install(tmp_path_factory.mktemp("toy_dist"))
    sys.path.insert(0, str(root))
    yield root
    sys.path.remove(str(root))
    sys.modules.pop("toy_engine", None)


def test_registry_lists_the_toy_engine(toy_path):
    assert "toy" in backend_names()
    assert isinstance(get_backend("toy"), EngineBackend)
    assert backend_names()[:4] == ["reference", "mujoco", "exudyn", "pymunk"]


def test_toy_refuses_what_it_lacks_before_work(toy_path):
    toy = get_backend("toy")
    lacking = sorted(set(REQUIRING) - toy.capabilities)
    assert lacking
    for cap in lacking:
        with pytest.raises(UnsupportedScenario, match="scenario key '.*capability '"):
            toy.check(requiring(cap))


def test_toy_runs_what_it_claims_and_agrees(toy_path):
    toy = get_backend("toy")
    for cap in sorted(toy.capabilities):
        sc = requiring(cap)
        assert required_capabilities(sc) <= toy.capabilities
        ds = toy.simulate(sc)
        assert ds.attrs["status"] == "completed" and ds.attrs["backend"] == "toy"
        ref = pendulab.simulate(sc, backend="reference")
        # the same equations: the world positions agree to the integration tolerance
        for v in ("xM", "yM", "x1", "y1", "x2", "y2", "l2", "phi2_dot"):
            np.testing.assert_allclose(ds[v].values, ref[v].values, atol=1e-6, err_msg=v)
        np.testing.assert_allclose(ds["energy"].values, ref["energy"].values, atol=1e-6)
        np.testing.assert_allclose(ds["tension"].values, ref["tension"].values, atol=1e-4)


def test_contract_tests_pass_for_the_toy_engine(toy_path, monkeypatch):
    """The per-backend contract tests, run for the engine registered after their collection."""
    contract_tests.test_backend_satisfies_protocol("toy")
    contract_tests.test_capabilities_are_known("toy")
    contract_tests.test_unknown_engine_option_is_a_named_error("toy")
    contract_tests.test_explicit_t_eval_is_honoured("toy")
    contract_tests.test_initial_state_argument("toy")
    contract_tests.test_read_only_t_eval("toy")
    references: dict = {}
    for scenario in contract_tests.SCENARIOS:
        contract_tests.test_contract("toy", scenario, references)
    toy = get_backend("toy")
    for cap in sorted(set(REQUIRING) - toy.capabilities):
        with monkeypatch.context() as m:
            contract_tests.test_lacking_capability_is_refused_before_any_work("toy", cap, m)


def test_validate_picks_up_the_toy_engine(toy_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(toy_path), *filter(None, [os.environ.get("PYTHONPATH")])])}
    out = subprocess.run(
        [sys.executable, "-c", "import sys; from pendulab.cli import main; sys.exit(main())",
         "--no-progress", "validate", "engine_agreement", "--backends", "toy"],
        env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    rows = [line.split() for line in out.stdout.splitlines()]
    toy_rows = [r for r in rows if len(r) > 2 and r[1] == "toy"]
    assert toy_rows and toy_rows[0][-1] == "completed", out.stdout
    pos_max = float(toy_rows[0][3])
    assert pos_max < 1e-5
