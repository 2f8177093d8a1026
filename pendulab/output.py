"""Outputs that appear whole or not at all.

Two tools, used by every command and writer in the package:

* :func:`atomic_path` for one file: the writer fills a temporary file beside the target, which
  is moved onto the target (one ``os.replace``, atomic on POSIX within a file system) when the
  block succeeds and removed when it fails;
* :func:`staged_output` for a command's folder: the command writes its whole tree into a hidden
  staging folder beside the target; on success the staging folder and the target are swapped
  (one atomic exchange on Linux), so the folder holds the old run or the new one, never a mix
  and no stale file of an earlier run; on any error the staging folder is removed.
  ``merge=True`` moves the files into the target instead (for a file written into a folder the
  user owns, e.g. a report beside other files).

A run killed part-way leaves a staging folder named after its process; the next run into the
same place removes those of processes that no longer run (:func:`clean_stale`). Every OS error
on writing (read-only or full disk, a file where a folder is meant) is an :class:`OutputError`.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from pendulab.errors import UserError

__all__ = ["OutputError", "atomic_path", "check_output_dir", "check_output_file", "clean_stale",
           "current_umask", "staged_output", "write_text_atomic"]


class OutputError(UserError):
    """An output cannot be written: the message names the path and the system's reason."""


def _output_error(path: Path, exc: OSError) -> OutputError:
    return OutputError(f"output '{path}': cannot be written ({exc.strerror or exc})")


def current_umask() -> int:
    """The process's umask. Linux shows it in /proc (a read that changes nothing); elsewhere
    it is set and put back at once (there is no call that only reads it)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):  # pragma: no cover
        pass
    mask = os.umask(0o022)  # pragma: no cover
    os.umask(mask)  # pragma: no cover
    return mask  # pragma: no cover


def _as_created(path: str | Path, mode: int) -> None:
    """Give a temporary file or folder (mkstemp: 0600, mkdtemp: 0700) the mode a plain
    ``open``/``mkdir`` would have given it (``mode`` less the umask): outputs stay readable by
    the group where the user's umask says so."""
    os.chmod(path, mode & ~current_umask())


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
    if path.is_dir():
        raise OutputError(f"output '{path}': is a folder, expected a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
        os.close(fd)
        _as_created(name, 0o666)
    except OSError as exc:
        raise _output_error(path, exc) from None
    tmp = Path(name)
    try:
        yield tmp
        if durable:
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError) and exc.errno in _WRITE_ERRNOS:
            raise _output_error(path, exc) from None
        raise
    if durable:
        _fsync_dir(path.parent)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` whole or not at all; returns ``path``."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


#: OS errors that writing an output can meet through no fault of the program
_WRITE_ERRNOS = frozenset({errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC, errno.EDQUOT,
                           errno.ENOTDIR, errno.EISDIR, errno.EEXIST, errno.ENAMETOOLONG,
                           errno.EFBIG, errno.ELOOP})
_STAGE_SUFFIX = ".partial"
_OLD_SUFFIX = ".old"


def _stage_prefix(target: Path) -> str:
    return f".{target.name}."


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def clean_stale(target: str | Path) -> list[Path]:
    """Remove the staging folders beside ``target`` left by runs that were killed (their
    process is gone); restore the old tree if a run died between the two renames of a swap
    without the atomic exchange. Returns what was removed."""
    target = Path(target)
    prefix = _stage_prefix(target)
    removed = []
    try:
        entries = list(target.parent.iterdir())
    except OSError:
        return removed
    for entry in entries:
        name = entry.name
        if not name.startswith(prefix) or not name.endswith((_STAGE_SUFFIX, _OLD_SUFFIX)):
            continue
        pid_text = name[len(prefix):].split(".", 1)[0]
        if not pid_text.isdigit() or _alive(int(pid_text)):
            continue
        if name.endswith(_OLD_SUFFIX) and not target.exists():
            entry.rename(target)  # the old output, put back where the dead run took it from
            continue
        shutil.rmtree(entry, ignore_errors=True)
        removed.append(entry)
    return removed


def _check_folder_for(target: Path) -> None:
    """``target``'s parent is (or becomes) a folder this process can write into."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _output_error(target, exc) from None
    try:  # a real write, not os.access: a read-only mount or /proc says so only here
        os.rmdir(tempfile.mkdtemp(prefix=f"{_stage_prefix(target)}{os.getpid()}.",
                                  suffix=_STAGE_SUFFIX, dir=target.parent))
    except OSError as exc:
        raise _output_error(target, exc) from None


def check_output_dir(target: str | Path) -> Path:
    """Check, before any work, that ``target`` can become an output folder: not a file, its
    parent a writable folder (created if missing). Raises :class:`OutputError`."""
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise OutputError(f"output '{target}': exists and is not a folder")
    _check_folder_for(target)
    return target


def check_output_file(path: str | Path) -> Path:
    """Check, before any work, that ``path`` can become an output file: not a folder, its
    parent a writable folder (created if missing). Raises :class:`OutputError`."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"output '{path}': is a folder, expected a file name")
    _check_folder_for(path)
    return path


def _libc_renameat2():
    name = ctypes.util.find_library("c")
    if name is None:  # pragma: no cover
        return None
    fn = getattr(ctypes.CDLL(name, use_errno=True), "renameat2", None)
    if fn is not None:
        fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                       ctypes.c_uint]
    return fn


_RENAMEAT2 = _libc_renameat2()
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one atomic step (Linux renameat2); False where unsupported."""
    if _RENAMEAT2 is None:  # pragma: no cover
        return False
    rc = _RENAMEAT2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):  # file system without exchange
        return False
    raise OSError(err, os.strerror(err), str(b))


def _swap_in(stage: Path, target: Path) -> None:
    """Make ``stage`` the new ``target``; the old tree ends in ``stage`` (to be removed)."""
    if not target.exists():
        os.rename(stage, target)
        return
    if _exchange(stage, target):
        return
    # no atomic exchange: two renames; a run killed between them is repaired by clean_stale
    old = stage.with_name(stage.name[: -len(_STAGE_SUFFIX)] + _OLD_SUFFIX)  # pragma: no cover
    os.rename(target, old)  # pragma: no cover
    os.rename(stage, target)  # pragma: no cover
    os.rename(old, stage)  # pragma: no cover


def _merge_in(stage: Path, target: Path) -> None:
    target.mkdir(parents=True, exist_ok=True)
    for item in sorted(stage.rglob("*")):
        dest = target / item.relative_to(stage)
        if item.is_dir():
            dest.mkdir(parents=True, exist_ok=True)
        else:
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(item, dest)


@contextlib.contextmanager
def staged_output(target: str | Path, *, keep: tuple[str, ...] = (), merge: bool = False
                  ) -> Iterator[Path]:
    """A staging folder that becomes ``target`` as a whole when the block succeeds.

    ``keep`` names entries of the old ``target`` that carry over into the new tree (a sweep's
    resumable ``store``, written in place); ``merge=True`` moves the staged files into
    ``target`` beside what is there instead of replacing it. The target is checked and stale
    staging of killed runs is removed before the block runs. OS errors on writing are
    :class:`OutputError`.
    """
    target = check_output_dir(target)
    # a merge stages inside the target (which stays), a replacement beside it (it is swapped)
    anchor = target / "_merge" if merge else target
    if merge:
        try:
            target.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _output_error(target, exc) from None
    clean_stale(anchor)
    try:
        stage = Path(tempfile.mkdtemp(prefix=f"{_stage_prefix(anchor)}{os.getpid()}.",
                                      suffix=_STAGE_SUFFIX, dir=anchor.parent))
        _as_created(stage, 0o777)  # the folder that becomes the target
    except OSError as exc:
        raise _output_error(target, exc) from None
    carried: list[str] = []
    try:
        yield stage
        if merge:
            _merge_in(stage, target)
        else:
            for name in keep:
                if (target / name).exists() and not (stage / name).exists():
                    os.rename(target / name, stage / name)
                    carried.append(name)
            _swap_in(stage, target)
            carried.clear()
    except BaseException as exc:
        for name in carried:  # a failed swap gives the kept entries back
            os.rename(stage / name, target / name)
        shutil.rmtree(stage, ignore_errors=True)
        if isinstance(exc, OSError) and exc.errno in _WRITE_ERRNOS:
            raise _output_error(target, exc) from None
        raise
    shutil.rmtree(stage, ignore_errors=True)
