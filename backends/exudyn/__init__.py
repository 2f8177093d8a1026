"""Exudyn backend: the rig built from Exudyn items (see :mod:`.backend`)."""

from .backend import ACCURATE_OPTIONS, OPTIONS, ExudynBackend

__all__ = ["ExudynBackend", "OPTIONS", "ACCURATE_OPTIONS"]
