"""MuJoCo's warnings as Python warnings, not lines in ``MUJOCO_LOG.TXT``.

MuJoCo's default warning handler prints the warning and appends it to ``MUJOCO_LOG.TXT`` in
the current working directory, so a run that diverges (``Nan, Inf or huge value in QACC``)
leaves that file wherever the user happens to be, the repository root included. The backend
already reports such a run as ``status = "diverged"``; the warning itself goes to Python's
``warnings`` machinery, where a caller can filter, record or raise it.
"""

from __future__ import annotations

import warnings

import mujoco

__all__ = ["MujocoWarning", "route_warnings"]


class MujocoWarning(RuntimeWarning):
    """A warning issued by the MuJoCo engine (instability, a full constraint buffer...)."""


def _warn(message: str) -> None:
    warnings.warn(f"MuJoCo: {message}", MujocoWarning, stacklevel=2)


def route_warnings() -> None:
    """Install the handler (process-wide, as MuJoCo's handler is); idempotent."""
    mujoco.set_mju_user_warning(_warn)
