"""Outputs that appear whole or not at all.

Two tools, used by every command and writer in the package:

* :func:`atomic_path` for one file: the writer fills a temporary file beside the target, which
  is moved onto the target (one ``os.replace``, atomic on POSIX within a file system) when the
  block succeeds and removed when it fails;
* :func:`staged_output` for a folder: a command writes into a hidden staging folder next to
  the target; on success its files are moved into the target (created if missing, existing
  files of the same name replaced), on any error the staging folder is removed.

Either way a failed or interrupted run leaves no partial file behind.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_path", "write_text_atomic", "staged_output"]


def _fsync_dir(path: Path) -> None:
    # makes the rename itself durable; a platform that cannot open a directory skips it
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path, *, suffix: str = ".tmp", durable: bool = False
                ) -> Iterator[Path]:
    """A temporary file beside ``path`` that becomes ``path`` when the block succeeds.

    The temporary name is hidden (``.NAME.XXXX`` + ``suffix``; give the real extension when
    the writer picks its format from it, e.g. ``suffix=".mp4"`` for ffmpeg) and lies in the
    same folder, so the final move is a rename. The parent folder is created if missing.
    ``durable=True`` also flushes the file and the folder to disk (``fsync``), for stores
    that must survive a power cut, not only a crash of the process.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        if durable:
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if durable:
        _fsync_dir(path.parent)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` whole or not at all; returns ``path``."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


@contextlib.contextmanager
def staged_output(target: str | Path) -> Iterator[Path]:
    """A staging folder whose files move into ``target`` when the block succeeds."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial",
                                  dir=target.parent))
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    target.mkdir(parents=True, exist_ok=True)
    for item in sorted(stage.rglob("*")):
        rel = item.relative_to(stage)
        dest = target / rel
        if item.is_dir():
            dest.mkdir(parents=True, exist_ok=True)
        else:
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(item, dest)
    shutil.rmtree(stage, ignore_errors=True)
