"""The names of a Trajectory's variables (SI units in :data:`pendulab.trajectory.UNITS`), in a
module that imports nothing, so that scenario rules can name them without loading the model."""

from __future__ import annotations

__all__ = ["COORDINATES", "POSITIONS", "RATES", "VARIABLES"]

COORDINATES = ("l1", "l2", "phi1", "phi2")
RATES = ("l1_dot", "l2_dot", "phi1_dot", "phi2_dot")
POSITIONS = ("xM", "yM", "x1", "y1", "x2", "y2")
VARIABLES = (*COORDINATES, *RATES, "X0", *POSITIONS, "tension", "friction", "F_em", "energy",
             "slack")
