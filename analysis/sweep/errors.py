"""The error of the sweep machinery."""

from __future__ import annotations

__all__ = ["SweepError"]


class SweepError(RuntimeError):
    """A sweep cannot start, resume or finish (bad definition, store mismatch, failed point)."""
