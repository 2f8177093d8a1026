"""Atomic files and staged folders: a write appears whole or not at all."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from pendulab.errors import UserError
from pendulab.output import (
    OutputError,
    atomic_path,
    check_output_dir,
    check_output_file,
    clean_stale,
    staged_output,
    write_text_atomic,
)


@pytest.mark.parametrize("durable", [False, True])
def test_atomic_path_replaces_the_target_only_on_success(tmp_path, durable):
    target = tmp_path / "sub" / "data.txt"
    with atomic_path(target, durable=durable) as tmp:
        assert tmp.parent == target.parent and tmp.name.startswith(".data.txt.")
        tmp.write_text("first")
        assert not target.exists()
    assert target.read_text() == "first"
    with pytest.raises(RuntimeError, match="writer failed"), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("writer failed")
    assert target.read_text() == "first"
    assert sorted(p.name for p in target.parent.iterdir()) == ["data.txt"]


def test_atomic_path_keeps_the_suffix_a_writer_needs(tmp_path):
    with atomic_path(tmp_path / "v.mp4", suffix=".mp4") as tmp:
        assert tmp.suffix == ".mp4"
        tmp.write_bytes(b"x")
    assert (tmp_path / "v.mp4").read_bytes() == b"x"


def test_write_text_atomic(tmp_path):
    path = write_text_atomic(tmp_path / "a.toml", "k = 1\n")
    assert path.read_text(encoding="utf-8") == "k = 1\n"


def test_staged_output_moves_files_in_or_nothing(tmp_path):
    out = tmp_path / "out"
    with staged_output(out) as stage:
        (stage / "a.txt").write_text("a")
        (stage / "d").mkdir()
        (stage / "d" / "b.txt").write_text("b")
    assert (out / "a.txt").read_text() == "a" and (out / "d" / "b.txt").read_text() == "b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    with pytest.raises(KeyError), staged_output(tmp_path / "failed") as stage:
        (stage / "c.txt").write_text("c")
        raise KeyError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_staged_output_replaces_the_folder_as_a_whole(tmp_path):
    out = tmp_path / "out"
    with staged_output(out) as stage:
        (stage / "old.csv").write_text("old")
        (stage / "data.nc").write_text("old")
    with staged_output(out) as stage:
        (stage / "data.nc").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == ["data.nc"]
    assert (out / "data.nc").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_staged_output_keeps_what_it_is_told_to(tmp_path):
    out = tmp_path / "out"
    (out / "store").mkdir(parents=True)
    (out / "store" / "point.nc").write_text("resumable")
    (out / "stale.png").write_text("stale")
    with staged_output(out, keep=("store",)) as stage:
        (stage / "plot.png").write_text("new")
    assert sorted(p.name for p in out.iterdir()) == ["plot.png", "store"]
    assert (out / "store" / "point.nc").read_text() == "resumable"


def test_staged_output_merge_keeps_the_neighbours(tmp_path):
    (tmp_path / "mine.txt").write_text("mine")
    with staged_output(tmp_path, merge=True) as stage:
        (stage / "report.html").write_text("r")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt", "report.html"]


def test_a_failed_block_leaves_the_old_folder(tmp_path):
    out = tmp_path / "out"
    with staged_output(out) as stage:
        (stage / "a.txt").write_text("old")
    with pytest.raises(RuntimeError), staged_output(out) as stage:
        (stage / "a.txt").write_text("half")
        raise RuntimeError("killed")
    assert (out / "a.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_staging_of_a_dead_run_is_cleaned_by_the_next(tmp_path):
    out = tmp_path / "out"
    dead = _dead_pid()
    stale = tmp_path / f".out.{dead}.abc123.partial"
    (stale / "sub").mkdir(parents=True)
    live = tmp_path / f".out.{os.getpid()}.def456.partial"
    live.mkdir()
    with staged_output(out) as stage:
        (stage / "a.txt").write_text("a")
    assert not stale.exists()
    assert live.exists()  # a run still going keeps its staging
    live.rmdir()


def test_an_old_tree_taken_by_a_dead_swap_is_put_back(tmp_path):
    out = tmp_path / "out"
    old = tmp_path / f".out.{_dead_pid()}.xyz.old"
    old.mkdir()
    (old / "a.txt").write_text("old")
    clean_stale(out)
    assert (out / "a.txt").read_text() == "old"


def test_output_checks(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="exists and is not a folder"):
        check_output_dir(f)
    with pytest.raises(OutputError, match="cannot be written"):
        check_output_dir(f / "sub")
    with pytest.raises(OutputError, match="is a folder"):
        check_output_file(tmp_path)
    with pytest.raises(OutputError, match="is a folder"), atomic_path(tmp_path):
        pass
    assert issubclass(OutputError, UserError)
    assert check_output_dir(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "new"]


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
def test_writing_where_nothing_can_be_written_is_an_output_error():
    with pytest.raises(OutputError, match="'/proc/x/out'"), staged_output("/proc/x/out"):
        pass
    with pytest.raises(OutputError, match="'/proc/r.html'"):
        write_text_atomic("/proc/r.html", "x")


def test_a_full_disk_is_an_output_error(tmp_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("needs /dev/full")
    with pytest.raises(OutputError, match="cannot be written"), staged_output(
            tmp_path / "out") as stage:
        (stage / "data.nc").symlink_to("/dev/full")  # a file on a disk with no space left
        with open(stage / "data.nc", "w") as fh:
            fh.write("x" * 10000)
            fh.flush()
    assert not (tmp_path / "out").exists()
