"""Excitation kind codes understood by the compiled reference kernel.

A module of its own so that :mod:`.excitation` (which picks the excitation a scenario names,
crank included) and :mod:`.crank` (which reports its codes) both import it without importing
each other.
"""

from __future__ import annotations

__all__ = ["KIND_NONE", "KIND_SINE", "KIND_CRANK_SERVO_SINE"]

KIND_NONE = 0
KIND_SINE = 1
KIND_CRANK_SERVO_SINE = 2
