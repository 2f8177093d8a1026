"""The error of the sweep machinery."""

from __future__ import annotations

from pendulab.errors import UserError

__all__ = ["SweepError"]


class SweepError(UserError):
    """A sweep cannot start, resume or finish (bad definition, store mismatch, failed point)."""
