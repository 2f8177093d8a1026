"""Scenario files: loading, overrides, variants, and clean errors for every kind of bad input."""

from __future__ import annotations

import math
import re
import tomllib

import pytest
from hypothesis import given
from hypothesis import strategies as st

import pendulab
from pendulab.scenario import Scenario, ScenarioError, list_scenarios, load_scenario

PAPER_SET = ["conservative", "sam_limit", "fig08_friction", "fig09_bifurcation"]


@pytest.mark.parametrize("name", list_scenarios())
def test_every_bundled_scenario_loads(name):
    sc = load_scenario(name)
    assert sc.name
    assert sc.hash == load_scenario(name).hash


@pytest.mark.parametrize("name", PAPER_SET)
def test_foundation_scenarios_have_quick_variants(name):
    sc = load_scenario(f"{name}:quick")
    assert "quick" in sc.tags
    assert sc.simulation.t_end <= load_scenario(name).simulation.t_end


def test_overrides_and_replace():
    sc = load_scenario("fig09_bifurcation", overrides={"excitation.omega": 8.5, "rig.M": 1.2})
    assert sc.excitation.omega == 8.5 and sc.rig.M == 1.2
    sc2 = sc.replace(**{"friction.mu": [0.002, 0.003]})
    assert sc2.friction.mu == (0.002, 0.003)
    assert sc2.hash != sc.hash
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.rig.M = 3.0


def test_engine_options_are_free_form_tables():
    sc = load_scenario("fig09_bifurcation", overrides={"backends.mujoco.timestep": 1e-3})
    assert sc.backend_options("mujoco")["timestep"] == 1e-3


@pytest.mark.parametrize("key, value, fragment", [
    ("rig.M", -1.0, "'rig.M' = -1.0: must lie in (0, 1e+06] kg"),
    ("rig.m1", 0.0, "'rig.m1' = 0.0: must lie in (0, 1e+06] kg"),
    ("initial.l1", 0.0, "'initial.l1' = 0.0"),
    ("initial.l1", 20.0, "'initial.l1' = 20.0"),
    ("simulation.rtol", -1e-6, "'simulation.rtol' = -1e-06: must lie in [1e-15, 1)"),
    ("simulation.atol", 0.0, "'simulation.atol' = 0.0"),
    ("rig.nonsense", 1.0, "'rig.nonsense' = 1.0: unknown key"),
    ("rig.M", "heavy", "'rig.M' = 'heavy': expected a number"),
    ("rig.connection", "glue", "'rig.connection' = 'glue': must be one of"),
    ("friction.mu", [0.1], "'friction.mu' = [0.1]: expected an array of 2 values"),
    ("friction.mu", [-0.1, 0.1], "'friction.mu'"),
    ("coils.enabled", "yes", "'coils.enabled' = 'yes': expected true or false"),
    ("simulation.t_end", math.inf, "'simulation.t_end' = inf: expected a finite number"),
])
def test_bad_values_name_key_and_value(key, value, fragment):
    with pytest.raises(ScenarioError) as exc:
        load_scenario("fig09_bifurcation", overrides={key: value})
    assert fragment in str(exc.value)


def test_l1_upper_bound_uses_X0_at_start():
    sc = load_scenario("fig09_bifurcation")
    upper = sc.rig.Ln - sc.rig.s - sc.excitation.f0 * math.sin(sc.excitation.theta)
    with pytest.raises(ScenarioError, match="initial.l1"):
        load_scenario("fig09_bifurcation", overrides={"initial.l1": upper + 1e-9})
    assert load_scenario("fig09_bifurcation", overrides={"initial.l1": upper - 1e-6})


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[rig\nM = 1")
    with pytest.raises(ScenarioError, match="invalid TOML"):
        load_scenario(bad)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ScenarioError):
        load_scenario(binary)
    with pytest.raises(ScenarioError, match="variant"):
        load_scenario("conservative:nosuch")


def test_base_inheritance(tmp_path):
    child = tmp_path / "child.toml"
    base = pendulab.scenario.scenario_dir() / "fig09_bifurcation.toml"
    child.write_text(f'base = "{base}"\nname = "child"\n[excitation]\nomega = 8.9\n')
    sc = load_scenario(child)
    assert sc.name == "child" and sc.excitation.omega == 8.9 and sc.rig.Ln == 12.0


# hypothesis: malformed scenario text always gives the clean error, never a traceback

_keys = st.sampled_from(["rig", "excitation", "friction", "initial", "simulation", "coils",
                         "sweep", "junk", "backends", "study"])
_subkeys = st.sampled_from(["M", "m1", "l1", "rtol", "mu", "kind", "enabled", "omega", "x",
                            "model", "t_end", "center", "values"])
_values = st.one_of(
    st.integers(-5, 5), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5),
    st.booleans(), st.lists(st.floats(-1, 1), max_size=3), st.just({}),
)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{}"


def _named_keys(message: str) -> set[str]:
    """The dotted keys a message names as ``scenario key 'KEY'`` or mentions as a bound."""
    return set(re.findall(r"'([A-Za-z_][\w.]*)'", message)) | set(
        re.findall(r"\b([a-z]\w*\.[\w.]+)\b", message))


@given(st.lists(st.tuples(_keys, _subkeys, _values), max_size=6))
def test_hypothesis_malformed_tables(tmp_path_factory, entries):
    lines = []
    for table, key, value in entries:
        lines.append(f"[{table}]\n{key} = {_toml_value(value)}\n")
    text = "\n".join(lines)
    path = tmp_path_factory.mktemp("h") / "s.toml"
    path.write_text(text)
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        with pytest.raises(ScenarioError, match="invalid TOML") as exc:
            load_scenario(path)
        assert str(path) in str(exc.value)
        return
    try:
        sc = load_scenario(path)
    except ScenarioError as exc:
        message = str(exc)
        assert message.startswith("scenario key '")
        # the key at fault is one the file set (a table or one of its keys), named in full
        written = {table for table, _, _ in entries} | {f"{t}.{k}" for t, k, _ in entries}
        assert _named_keys(message) & written, message
    else:
        assert isinstance(sc, Scenario)


@given(st.binary(max_size=200))
def test_hypothesis_garbage_bytes(tmp_path_factory, blob):
    path = tmp_path_factory.mktemp("g") / "g.toml"
    path.write_bytes(blob)
    try:
        load_scenario(path)
    except ScenarioError:
        pass


_override_keys = st.one_of(
    st.text(max_size=40),
    st.lists(st.sampled_from(["rig", "M", "Ln", "initial", "l1", "coils", "coil", "turns",
                              "friction", "mu", "backends", "mujoco", "x", "source", ""]),
             min_size=1, max_size=4).map(".".join),
)
_override_values = st.one_of(st.text(max_size=20), st.sampled_from(
    ["-1", "0", "0.5", "1e9", "nan", "inf", "[1, 2]", "[-1, 0]", "true", "{}", "'x'"]))


@given(_override_keys, _override_values)
def test_hypothesis_cli_overrides(key, value):
    """Any ``--set KEY=VALUE`` loads or fails with a message that names KEY in full."""
    from pendulab.scenario import parse_overrides

    ov = parse_overrides([f"{key}={value}"])
    try:
        load_scenario("conservative", overrides=ov)
    except ScenarioError as exc:
        (name,) = ov
        message = str(exc)
        assert (f"'{name}'" in message or repr(name) in message
                or name in _named_keys(message)), message


def test_rules_are_checked_once_per_field():
    """Each rule fires for its own key, also where the key is only an override away."""
    cases = {
        "rig.Ln": (0.5, "'initial.l1' = 0.49: must lie in (rig.pulley_radius + rig.m1_radius, "
                        "rig.Ln - rig.s - X0(0))"),
        "rig.k": (0.0, "'rig.k' = 0.0: must be > 0 for connection = 'spring'"),
        "coils.duty": (1.0, "'coils.duty' = 1.0: must lie in (0, 1)"),
        "lyapunov.n_exponents": (9, "'lyapunov.n_exponents' = 9: must be in 1..8"),
        "coils.current": (-1.0, "use coils.sign for the polarity"),
        "sweep.record_from": (9000, "must be < sweep.periods = 8000"),
        "simulation.t_end": (-1.0, "must be > simulation.t_start = 0.0"),
        "rig.M.x": (1.0, "'rig.M.x' = 1.0: 'rig.M' is not a table"),
        "rig.bogus.x": (1.0, "'rig.bogus.x' = 1.0: unknown key (no 'bogus' in 'rig')"),
        "source": ("x.toml", "'source' = 'x.toml': set by the loader"),
    }
    for key, (value, fragment) in cases.items():
        with pytest.raises(ScenarioError) as exc:
            load_scenario("fig09_bifurcation", overrides={key: value})
        assert fragment in str(exc.value), (key, str(exc.value))


def test_check_section_applies_the_rules_to_a_table_built_in_code():
    from dataclasses import replace

    from pendulab.scenario import check_section

    coils = Scenario().coils
    check_section(coils, "coils")
    with pytest.raises(ScenarioError, match=r"'coils.magnet.inner_diameter' = 0.03: must be <"):
        check_section(replace(coils, magnet=replace(coils.magnet, inner_diameter=0.03)), "coils")


def test_rig_link_is_a_rope_by_default_and_refuses_other_values():
    from pendulab.errors import UserError

    sc = pendulab.load_scenario("table1/case04")
    assert sc.rig.link == "unilateral"
    assert pendulab.load_scenario("table1/case04", {"rig.link": "bilateral"}).rig.link == (
        "bilateral")
    with pytest.raises(UserError, match="rig.link"):
        pendulab.load_scenario("table1/case04", {"rig.link": "elastic"})
