"""The documentation site: it builds with ``mkdocs build --strict`` (a warning fails it), its
generated reference pages hold every scenario key and every engine option as the code
declares them, every bundled variant says what it is, and the gallery's and the README's
pictures are there."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import subprocess
import sys
import tomllib
import typing
from pathlib import Path

import pytest

from pendulab.registry import backend_names, get_backend
from pendulab.scenario import UNIT, Rig, Scenario, field_unit, scenario_dir

ROOT = Path(__file__).resolve().parents[1]
HOOKS = ROOT / "docs" / "hooks"


def _hook_module(name: str):
    """A module of docs/hooks (a folder of scripts, not a package), imported by path."""
    if str(HOOKS) not in sys.path:
        sys.path.insert(0, str(HOOKS))  # the hooks import each other by name
    spec = importlib.util.spec_from_file_location(f"docs_hooks_{name}", HOOKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


def _leaf_fields(cls: type = Scenario, prefix: str = ""):
    """(dotted key, field) of every scenario key that holds a value, section by section."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        if dataclasses.is_dataclass(hints[f.name]):
            yield from _leaf_fields(hints[f.name], key)
        elif f.name not in ("source", "variant"):
            yield key, f


def test_the_site_builds_without_warnings(tmp_path):
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(site)], cwd=ROOT, capture_output=True, text=True, env=env,
                          timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    for page in ("reference/scenario-keys", "reference/engine-options", "reference/scenarios",
                 "gallery", "api", "getting-started", "contributing", "physics"):
        assert (site / page / "index.html").is_file(), page
    notebooks = sorted(p.stem for p in (ROOT / "examples").glob("*.ipynb"))
    assert notebooks
    for name in notebooks:
        assert (site / "examples" / name / "index.html").is_file(), name
    api = (site / "api" / "index.html").read_text()
    assert "load_scenario" in api and "run_validation" in api  # docstrings were collected


def test_the_scenario_reference_holds_every_key_with_its_unit_and_default():
    page = _hook_module("reference_pages").scenario_keys_page()
    rows = {line.split("|")[1].strip().strip("`"): line.split("|")
            for line in page.splitlines() if line.startswith("| `")}
    for key, f in _leaf_fields():
        assert key in rows, key
        unit = f.metadata.get(UNIT, "")
        assert rows[key][3].strip() == unit, (key, rows[key][3], unit)
    # the rules: a one_of field lists its choices, a bounded one its interval
    assert "`stick_slip`" in rows["friction.model"][5]
    assert "must lie in (0, 1e+06] kg" in rows["rig.M"][5]
    assert rows["rig.k"][3].strip() == field_unit(Rig, "k") == "N/m"
    assert rows["rig.k"][4].strip() == "`80.0`"


def test_every_number_key_states_its_unit_or_is_a_ratio_or_a_count():
    # keys whose values have no unit: ratios, counts, tolerances, and the sweep's values,
    # which are in the unit of the key they sweep
    unitless = {"friction.mu", "friction.static_ratio", "coils.duty", "coils.sign",
                "coils.coil.turns", "simulation.rtol", "simulation.atol",
                "simulation.max_steps", "lyapunov.rtol", "lyapunov.atol",
                "lyapunov.n_exponents", "sweep.periods", "sweep.record_from"}
    for key, f in _leaf_fields():
        numeric = str(f.type) in ("float", "int") or "tuple[float" in str(f.type)
        if not numeric or key.startswith(("sweep.values", "sweep.values2")):
            continue
        assert f.metadata.get(UNIT) or key in unitless, f"{key} declares no unit"


def test_the_engine_options_page_holds_every_registered_option():
    page = _hook_module("reference_pages").engine_options_page()
    for name in backend_names():
        assert f"## {name}" in page
        for key in type(get_backend(name)).OPTIONS:
            assert f"| `{key}` |" in page, (name, key)
    assert "in [1000, 1e+12]" in page  # a factory check's bounds, read from its closure


def test_every_bundled_variant_says_what_it_is():
    for path in sorted(scenario_dir().rglob("*.toml")):
        data = tomllib.loads(path.read_text())
        for name, table in data.get("variants", {}).items():
            own = table.get("description", "")
            assert own and own != data.get("description"), f"{path.name}:{name}"


def test_the_gallery_images_are_the_gallerys_list():
    gallery = _hook_module("gallery")
    listed = {f.image for f in gallery.GALLERY}
    on_disk = {p.name for p in gallery.IMAGES.glob("*.png")}
    assert listed == on_disk, (listed - on_disk, on_disk - listed)
    assert len({f.paper for f in gallery.GALLERY}) == len(gallery.GALLERY)


def test_the_readme_picture_is_a_rendered_frame():
    from PIL import Image

    rig = _hook_module("rig_picture")
    with Image.open(rig.PICTURE) as image:
        assert image.format == "PNG"
        assert f"{image.width}x{image.height}" == rig.SIZE
    assert rig.PICTURE.stat().st_size < 200_000
    readme = (ROOT / "README.md").read_text()
    assert "](docs/images/rig.png)" in readme[:3000]  # on the first screen


@pytest.mark.slow
def test_the_readme_picture_regenerates(tmp_path):
    """``make rig-picture``'s script writes a frame of the same size (MuJoCo off-screen)."""
    from PIL import Image

    rig = _hook_module("rig_picture")
    out = rig.draw(tmp_path / "rig.png")
    with Image.open(out) as image, Image.open(rig.PICTURE) as committed:
        assert image.size == committed.size
