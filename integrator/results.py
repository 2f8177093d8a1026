"""What an integration of the rig returns: :class:`RigRun` with its :class:`EventLog`, the
:class:`RigEquations` the kernel integrates, and the status names of the kernel's codes.

Shared by the compiled path (:mod:`.rig`) and the scipy cross-check (:mod:`.scipy_check`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pendulab.models import kernel as K

from . import dopri

__all__ = ["EventLog", "RigEquations", "RigRun", "STATUS_NAMES", "status_name"]

STATUS_NAMES = {
    dopri.COMPLETED: "completed",
    K.STATUS_L1_LOWER: "l1_lower_bound",
    K.STATUS_L1_UPPER: "l1_upper_bound",
    dopri.DIVERGED: "diverged",
    dopri.MAX_STEPS: "failed: maximum number of steps reached",
    dopri.STEP_TOO_SMALL: "failed: step size too small",
}


def status_name(code: int) -> str:
    """The status string of a kernel status code (terminal-event codes of the rig included)."""
    return STATUS_NAMES.get(int(code), f"failed: status {int(code)}")


@dataclass(frozen=True)
class EventLog:
    """Located events in time order: ``kind`` is the kernel's event index (``kernel.EV_*``)."""

    t: np.ndarray
    """Event times (s), at most ``event_capacity`` of them."""
    kind: np.ndarray
    y: np.ndarray
    """Rig states at the events (before a jump changed them), shape (m, n_state)."""
    n_located: int
    """Every located event, also those past the log's capacity."""


@dataclass(frozen=True)
class RigRun:
    """One integration of the rig.

    ``y`` holds the rig's state (``n_state`` columns: the 8 coordinates and rates, then yM, yM'
    of a unilateral cable, then LuGre's bristle states) at the output times ``t`` (s) reached.
    ``status``: "completed", "l1_lower_bound", "l1_upper_bound", "diverged" or "failed: ...".
    ``p`` is the parameter vector the kernel ran with. With ``tangents``: ``tangents`` (n_out,
    8, k) and ``tangents_final`` (8, k) are the tangent vectors (``Phi' = J Phi``) and
    ``trace_integral`` the integral of tr J (1, dimensionless) from ``t0`` to ``t_final``.
    ``n_accepted`` / ``n_rejected`` are -1 on the scipy path (solve_ivp does not report them).
    """

    t: np.ndarray
    y: np.ndarray
    modes: np.ndarray
    status: str
    t_final: float
    y_final: np.ndarray
    mode_final: int
    events: EventLog
    n_rhs: int
    n_accepted: int
    n_rejected: int
    p: np.ndarray
    tangents: np.ndarray | None = None
    tangents_final: np.ndarray | None = None
    trace_integral: float = float("nan")

    @property
    def completed(self) -> bool:
        return self.status == "completed"


@dataclass(frozen=True)
class RigEquations:
    """What the compiled kernel integrates: functions, parameter vector, event senses."""

    rhs: Any
    events: Any
    jump: Any
    p: np.ndarray
    directions: np.ndarray
    n_state: int
