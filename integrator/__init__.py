"""The compiled integrator, shared by the reference backend and every analysis.

* :mod:`.dopri`: the compiled Dormand-Prince 5(4) / DOP853 kernel with dense output, events and
  jumps, for any system of three jitted functions (``solve`` is its checked Python face);
* :mod:`.tableaus`: the methods' coefficients, as data;
* :mod:`.rig`: the one door for the rig: :func:`~.rig.integrate_rig` (a scenario, output
  times, keyword options) returning a :class:`~.rig.RigRun`.

Importing this package loads nothing compiled: the kernel is built (or loaded from numba's
cache) on its first call.
"""

from __future__ import annotations

from typing import Any

__all__ = ["integrate_rig", "RigRun", "EventLog", "status_name"]


def __getattr__(name: str) -> Any:
    # lazy: the rig door imports the scenario and kernel modules, which the generic kernel
    # (tests, other systems) does not need
    if name in __all__:
        from . import rig

        return getattr(rig, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
