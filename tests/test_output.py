"""Atomic files and staged folders: a write appears whole or not at all."""

from __future__ import annotations

import pytest

from pendulab.output import atomic_path, staged_output, write_text_atomic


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
    with pytest.raises(KeyError), staged_output(tmp_path / "failed") as stage:
        (stage / "c.txt").write_text("c")
        raise KeyError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
