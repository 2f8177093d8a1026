"""Scenarios as files a user writes: ``show`` writes TOML that loads back, ``base =`` names a
bundled scenario, ``new`` writes a commented file that loads, variants describe themselves,
and a mistyped name or key says what was meant."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from pendulab.cli import main
from pendulab.scenario import ScenarioError, list_scenarios, load_scenario
from pendulab.scenario_toml import scenario_template, scenario_toml
from pendulab.trajectory import read_trajectory


def _content(sc) -> dict:
    d = sc.to_dict()
    for key in ("source", "variant"):
        d.pop(key)
    return d


@pytest.mark.parametrize("name", list_scenarios())
def test_shown_toml_loads_back_to_the_same_scenario(tmp_path, name):
    sc = load_scenario(name)
    path = tmp_path / "shown.toml"
    path.write_text(scenario_toml(sc))
    back = load_scenario(path)
    assert _content(back) == _content(sc)


def test_show_then_run_gives_the_same_trajectory(tmp_path, capsys):
    assert main(["--no-progress", "show", "conservative:quick",
                 "--set", "simulation.t_end=0.5"]) == 0
    shown = tmp_path / "my.toml"
    shown.write_text(capsys.readouterr().out)
    assert main(["--no-progress", "run", str(shown), "-o", str(tmp_path / "a")]) == 0
    assert main(["--no-progress", "run", "conservative:quick", "--set", "simulation.t_end=0.5",
                 "-o", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert f"wrote: {tmp_path / 'a' / 'trajectory.nc'}" in out
    a = read_trajectory(tmp_path / "a" / "trajectory.nc")
    b = read_trajectory(tmp_path / "b" / "trajectory.nc")
    for var in ("l1", "l2", "phi1", "phi2"):
        np.testing.assert_array_equal(a[var].values, b[var].values)


def test_show_output_file_is_reported(tmp_path, capsys):
    out = tmp_path / "s.toml"
    assert main(["show", "fig09_bifurcation", "--set", "excitation.omega=8.5", "-o",
                 str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote: {out}"
    assert tomllib.loads(out.read_text())["excitation"]["omega"] == 8.5


def test_base_may_name_a_bundled_scenario(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('base = "fig09_bifurcation"\nname = "mine"\n[excitation]\nomega = 8.4\n')
    sc = load_scenario(path)
    ref = load_scenario("fig09_bifurcation")
    assert sc.name == "mine" and sc.excitation.omega == 8.4
    assert sc.rig == ref.rig and sc.sweep == ref.sweep


def test_a_file_beside_wins_over_a_bundled_name(tmp_path):
    (tmp_path / "conservative.toml").write_text('[rig]\nM = 2.0\n')
    path = tmp_path / "mine.toml"
    path.write_text('base = "conservative.toml"\n')
    assert load_scenario(path).rig.M == 2.0


def test_mistyped_base_says_did_you_mean(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('base = "fig09_bifurcaton"\n')
    with pytest.raises(ScenarioError, match=r"'base' = 'fig09_bifurcaton'.*did you mean "
                                            r"'fig09_bifurcation'"):
        load_scenario(path)


def test_mistyped_scenario_variant_and_key_say_did_you_mean():
    with pytest.raises(ScenarioError, match="did you mean 'conservative'"):
        load_scenario("conservativ")
    with pytest.raises(ScenarioError, match="did you mean 'quick'"):
        load_scenario("conservative:quik")
    with pytest.raises(ScenarioError, match=r"'rig\.MM'.*did you mean 'M'"):
        load_scenario("conservative", {"rig.MM": 1.0})
    with pytest.raises(ScenarioError, match=r"did you mean 'excitation'"):
        load_scenario("conservative", {"excitaton.omega": 1.0})


def test_unknown_key_in_a_file_says_did_you_mean(tmp_path):
    path = tmp_path / "x.toml"
    path.write_text('[simulation]\nt_ned = 3.0\n')
    with pytest.raises(ScenarioError, match=r"'simulation\.t_ned'.*did you mean 't_end'"):
        load_scenario(path)


def test_new_writes_a_commented_file_that_loads_as_its_base(tmp_path, capsys):
    out = tmp_path / "mine.toml"
    assert main(["new", "mine", "--from", "fig09_bifurcation", "-o", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote: {out}"
    text = out.read_text()
    assert text.startswith("# mine: a pendulab scenario starting from 'fig09_bifurcation'")
    assert 'base = "fig09_bifurcation"' in text
    assert "[rig]" in text and "# M = 1.135  # default 1.135; must lie in (0, 1e+06] kg" in text
    assert "[excitation.crank]" in text and "[coils.magnet]" in text
    sc, base = load_scenario(out), load_scenario("fig09_bifurcation")
    assert sc.name == "mine"
    assert {k: v for k, v in _content(sc).items() if k not in ("name", "description")} == {
        k: v for k, v in _content(base).items() if k not in ("name", "description")}
    # uncommenting a line is the whole job
    edited = text.replace("# omega = ", "omega = ", 1)
    out.write_text(edited.replace(f"omega = {base.excitation.omega!r}", "omega = 8.3", 1))
    assert load_scenario(out).excitation.omega == 8.3


def test_new_from_a_file_names_it_relative_to_the_new_file(tmp_path):
    (tmp_path / "a").mkdir()
    src = tmp_path / "a" / "src.toml"
    src.write_text('base = "conservative"\n[rig]\nM = 1.5\n')
    out = tmp_path / "b" / "mine.toml"
    out.parent.mkdir()
    assert main(["new", "mine", "--from", str(src), "-o", str(out)]) == 0
    assert 'base = "../a/src.toml"' in out.read_text()
    assert load_scenario(out).rig.M == 1.5


def test_new_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "mine.toml"
    out.write_text("# mine\n")
    assert main(["new", "mine", "-o", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert out.read_text() == "# mine\n"
    assert main(["new", "mine", "-o", str(out), "--force"]) == 0


def test_every_bundled_scenario_makes_a_template_that_loads(tmp_path):
    for name in list_scenarios(with_variants=False):
        path = tmp_path / "t.toml"
        path.write_text(scenario_template("t", name, load_scenario(name)))
        assert _content(load_scenario(path))["rig"] == _content(load_scenario(name))["rig"]


def test_variants_describe_themselves(capsys):
    sc = load_scenario("engine_agreement:friction_solenoid")
    base = load_scenario("engine_agreement")
    assert sc.description != base.description
    assert sc.description.startswith("Engine agreement with quasi-static Coulomb")
    assert main(["list"]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines()
                if line.strip().startswith("engine_agreement:friction_solenoid "))
    assert sc.description in line


def test_a_variant_description_key_is_its_description_not_an_override(tmp_path):
    path = tmp_path / "v.toml"
    path.write_text('description = "the base"\n[variants.slow]\ndescription = "slower"\n'
                    '[variants.slow.excitation]\nomega = 7.0\n')
    sc = load_scenario(f"{path}:slow")
    assert sc.description == "slower" and sc.excitation.omega == 7.0
    assert load_scenario(path).description == "the base"


def test_a_variant_without_a_description_names_its_overrides(tmp_path):
    path = tmp_path / "v.toml"
    path.write_text('description = "the base"\n[variants.slow.excitation]\nomega = 7.0\n')
    assert load_scenario(f"{path}:slow").description == \
        "variant of v: excitation.omega = 7.0"


def test_a_partial_table_completes_the_fields_own_default(tmp_path):
    path = tmp_path / "x.toml"
    path.write_text('[sweep.values2]\nnum = 3\n')
    values2 = load_scenario(path).sweep.values2
    assert (values2.start, values2.stop, values2.num) == (0.0, 0.0, 3)


def test_mistyped_engine_option_and_backend_say_did_you_mean():
    import pendulab

    sc = load_scenario("conservative:quick", {"backends.mujoco.timestpe": 1e-4})
    with pytest.raises(ScenarioError, match="did you mean 'timestep'"):
        pendulab.simulate(sc, backend="mujoco")
    with pytest.raises(ScenarioError, match="did you mean 'pymunk'"):
        pendulab.simulate("conservative:quick", backend="pymunc")
