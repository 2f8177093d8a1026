"""The command line explains itself: every option of every command has help text, and the
global flags and --version behave as documented."""

from __future__ import annotations

import argparse

import pytest

from pendulab.cli import CAMERAS, build_parser, main, version_lines


def _parsers(parser: argparse.ArgumentParser, path: str = "pendulab"):
    """(command path, parser) for the parser and every sub-command below it."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, f"{path} {name}")


def _options(parser: argparse.ArgumentParser):
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        yield action


def test_every_option_of_every_command_has_help_text():
    parsers = list(_parsers(build_parser()))
    assert len(parsers) > 10  # the walk reached the sub-commands
    missing = []
    for path, parser in parsers:
        visible = {a.dest for a in _options(parser) if a.help != argparse.SUPPRESS}
        for action in _options(parser):
            name = "/".join(action.option_strings) or action.dest
            if action.help == argparse.SUPPRESS:
                # hidden only as the old spelling of an option that is shown
                if action.dest not in visible:
                    missing.append(f"{path} {name} (hidden, and no visible option for it)")
            elif not (action.help or "").strip():
                missing.append(f"{path} {name}")
    assert not missing, "options without help text: " + ", ".join(missing)


def test_every_command_has_a_description():
    for path, parser in _parsers(build_parser()):
        if path != "pendulab":
            assert parser.description, path


def test_help_states_formats_and_choices(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["render", "--help"])
    text = capsys.readouterr().out
    assert "WxH" in text and "640x480" in text
    assert "{" + ",".join(CAMERAS) + "}" in text


def test_camera_outside_its_choices_is_a_user_error(capsys):
    assert main(["render", "conservative:quick", "--camera", "top", "-o", "x.mp4"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'top'" in err and "front" in err


def test_version_prints_the_package_and_each_engine(capsys):
    with pytest.raises(SystemExit) as exit_:
        build_parser().parse_args(["--version"])
    assert exit_.value.code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines == version_lines()
    import pendulab

    assert lines[0] == f"pendulab {pendulab.__version__}"
    assert [line.split()[0] for line in lines[1:]] == ["mujoco", "exudyn", "pymunk"]


@pytest.mark.parametrize("argv", [["--no-progress", "list"], ["list", "--no-progress"]])
def test_global_flag_before_or_after_the_command(argv):
    args = build_parser().parse_args(argv)
    assert args.no_progress is True


def test_no_flag_leaves_progress_to_the_environment():
    assert build_parser().parse_args(["list"]).no_progress is False


@pytest.mark.parametrize("flag", ["--backend", "--backends"])
def test_validate_takes_backend_and_its_old_spelling(flag):
    args = build_parser().parse_args(["validate", flag, "mujoco,pymunk"])
    assert args.backends == "mujoco,pymunk"


@pytest.mark.parametrize("flag", ["-o", "--output", "--report"])
def test_validate_report_as_output_and_its_old_spelling(flag):
    assert build_parser().parse_args(["validate", flag, "r.html"]).report == "r.html"


def test_mistyped_backend_says_did_you_mean(capsys):
    assert main(["run", "conservative:quick", "--backend", "mujuco"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "backend 'mujuco'" in err[0] and "did you mean 'mujoco'" in err[0]


def test_one_backend_commands_refuse_a_list(capsys):
    assert main(["sweep", "fig09_bifurcation:quick", "--backend", "mujoco,exudyn",
                 "-o", "x"]) == 2
    assert "one backend" in capsys.readouterr().err


def test_without_the_flag_the_environment_setting_stands(capsys):
    """PENDULAB_PROGRESS=0 (read at import) is not switched back on by a command."""
    from pendulab import progress

    was = progress.enabled()
    try:
        progress.set_enabled(False)
        assert main(["list"]) == 0
        assert not progress.enabled()
        progress.set_enabled(True)
        assert main(["list", "--no-progress"]) == 0
        assert not progress.enabled()
    finally:
        progress.set_enabled(was)


def test_camera_choices_are_the_cameras_of_the_mujoco_rig():
    import xml.etree.ElementTree as ET
    from pathlib import Path

    import pendulab.backends.mujoco as mj

    tree = ET.parse(Path(mj.__file__).parent / "rig.xml")
    assert tuple(c.get("name") for c in tree.iter("camera")) == CAMERAS


def test_no_progress_reaches_worker_processes_through_the_environment(monkeypatch):
    """A Dask or pool worker starts after the flag is read: it sees PENDULAB_PROGRESS=0."""
    import subprocess
    import sys

    from pendulab import progress

    monkeypatch.setenv("PENDULAB_PROGRESS", "1")
    was = progress.enabled()
    try:
        assert main(["list", "--no-progress"]) == 0
        child = subprocess.run(
            [sys.executable, "-c", "from pendulab import progress; print(progress.enabled())"],
            capture_output=True, text=True, check=True)
        assert child.stdout.strip() == "False"
    finally:
        progress.set_enabled(was)
