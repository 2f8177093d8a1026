"""How a friction law is added, checked against the code: no plugin group that nothing loads,
named law codes, the compiled laws in models/friction/ below the kernel, and a design document
(docs/design.md) that states that path."""

from __future__ import annotations

import ast
import re
import tomllib
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np
import pytest

import pendulab
from pendulab.models import kernel as K
from pendulab.models import parameters as P
from pendulab.models.friction.lugre import LuGre
from pendulab.scenario import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"


def _readme_bullet() -> str:
    """The "Where a change goes" bullet on friction laws and actuators (docs/design.md)."""
    text = (ROOT / "docs/design.md").read_text()
    start = text.index("- **A new friction law or actuator**")
    end = text.index("\n- **", start + 1)
    return text[start:end]


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def test_no_plugin_group_for_friction_laws_or_actuators():
    """Laws and actuators are compiled into the kernel: no entry-point group claims otherwise."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert set(project["entry-points"]) == {"pendulab.backends"}
    assert not list(entry_points(group="pendulab.actuators"))
    mentions = [path for pattern in ("*.py", "*.md", "*.toml") for path in ROOT.rglob(pattern)
                if ".venv" not in path.parts and "tests" not in path.parts
                and "pendulab.actuators" in path.read_text(errors="replace")]
    assert not mentions


def test_readme_states_the_real_path_of_a_friction_law():
    bullet = _readme_bullet()
    assert "entry point" not in bullet and "pendulab.actuators" not in bullet
    for path in re.findall(r"`([\w/]+\.py)`", bullet):
        where = ROOT / path if "/" in path else MODELS / "friction" / path
        assert where.is_file(), path
    for name in ("FRICTION_CODES", "FRICTION_STICK_SLIP"):
        assert name.split("_", 1)[0] in bullet
        assert hasattr(P, name)
    for fn in ("friction_coefficients", "accelerations", "events", "jump", "rhs"):
        assert f"`{fn}`" in bullet and callable(getattr(K, fn))
    assert "`pack`" in bullet and callable(P.pack)
    # the names a scenario accepts are the names the kernel's code table knows
    from pendulab.scenario import Friction, field_choices

    assert set(field_choices(Friction, "model")) == set(P.FRICTION_CODES)
    with pytest.raises(ScenarioError, match="friction.model"):
        pendulab.load_scenario("conservative", overrides={"friction.model": "toy"})


def test_kernel_branches_on_named_law_codes():
    source = (MODELS / "kernel.py").read_text()
    assert not re.search(r"P\.FRICTION\]\)?\s*[!=]=\s*\d", source)  # no bare numbers
    assert not re.search(r"\b(model|law)\s*[!=]=\s*\d", source)
    codes = {name: getattr(P, name) for name in dir(P) if name.startswith("FRICTION_")
             and name != "FRICTION_CODES"}
    assert sorted(codes.values()) == sorted(P.FRICTION_CODES.values())
    assert len(set(codes.values())) == len(codes)
    for name in codes:
        assert f"P.{name}" in source, name


def test_models_import_nothing_from_backends_and_laws_not_the_kernel():
    for path in MODELS.rglob("*.py"):
        backends = {n for n in _imports(path) if n.startswith("pendulab.backends")}
        assert not backends, (path, backends)
    below_kernel = [*(MODELS / "friction").glob("*.py"), MODELS / "rig_terms.py"]
    for path in below_kernel:
        assert not {n for n in _imports(path) if n.startswith("pendulab.models.kernel")}, path


@pytest.mark.parametrize("model", ["none", "coulomb_viscous", "stick_slip", "lugre"])
def test_each_code_selects_its_law_in_the_kernel(model):
    """friction_coefficients at a fast slide (v = 0.5 m/s at both pulleys) gives each law's
    sliding coefficient: 0 without friction, mu_i for the others (LuGre in steady sliding)."""
    sc = pendulab.load_scenario("conservative", overrides={
        "friction.model": model, "friction.mu": [0.02, 0.03], "friction.eps": 1e-4})
    packed = P.pack(sc)
    assert packed.p[P.FRICTION] == P.FRICTION_CODES[model]
    y = np.zeros(packed.n_state)
    y[4] = 0.5
    if model == "lugre":
        law = LuGre.from_scenario(sc)
        iz = int(packed.p[P.IDX_Z])
        y[iz], y[iz + 1] = law.steady_deflection(0.5, 1), law.steady_deflection(0.5, 2)
    f1, f2, _, _ = K.friction_coefficients(y, 0.0, packed.p)
    expected = (0.0, 0.0) if model == "none" else (0.02, 0.03)
    np.testing.assert_allclose((f1, f2), expected, rtol=1e-9, atol=1e-15)
