"""Exudyn backend: the rig built from Exudyn items (see :mod:`.backend`)."""

from .backend import ExudynBackend

OPTIONS = ExudynBackend.OPTIONS
ACCURATE_OPTIONS = ExudynBackend.ACCURATE_OPTIONS

__all__ = ["ExudynBackend", "OPTIONS", "ACCURATE_OPTIONS"]
