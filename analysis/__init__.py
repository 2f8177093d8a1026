"""Nonlinear-dynamics analyses: the system interface every analysis is written against
(:mod:`.system`: the stroboscopic map / flow of a scenario on any backend), stroboscopic maps,
Poincare sections, orbit diagrams, period detection, Lyapunov spectra (generic and the rig's
compiled variational loop), Kaplan-Yorke dimension, parameter sweeps and their plots.

Exponent convention for the forced rig: the 8 exponents of the state without a phase variable
(no structural zero exponent), see :data:`EXPONENT_CONVENTION`.

The names below are imported on first use (PEP 562): ``import pendulab.analysis.periods``
loads numpy only, not the compiled integrator, scipy or the sweep machinery.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> submodule that defines it
_EXPORTS: dict[str, str] = {
    "kaplan_yorke_dimension": "kaplan_yorke",
    **dict.fromkeys(("LyapunovResult", "lyapunov_from_tangent_flow", "lyapunov_spectrum",
                     "lyapunov_spectrum_map"), "lyapunov"),
    **dict.fromkeys(("BASIS_TRANSIENT", "OrbitContext", "orbit_chains", "orbit_point",
                     "parse_values"), "orbit_diagram"),
    **dict.fromkeys(("SetDistance", "detect_period", "set_distance"), "periods"),
    **dict.fromkeys(("STATE_NAMES", "Hyperplane", "phase_plane_plot", "poincare_plot",
                     "poincare_points_from_events", "section_crossings"), "poincare"),
    **dict.fromkeys(("ENGINE_EXPONENT_CONVENTION", "EXPONENT_CONVENTION"), "conventions"),
    **dict.fromkeys(("CheckedSpectrum", "RigLyapunovResult", "checked_spectrum",
                     "rig_spectrum"), "rig_lyapunov"),
    "forcing_period": "forcing",
    **dict.fromkeys(("SectionResult", "StroboscopicResult", "poincare_section",
                     "rig_equations", "stroboscopic_map"), "stroboscopic"),
    **dict.fromkeys(("Point", "PointResult", "StoredPoint", "SweepError", "SweepResult",
                     "collect", "continuation_chains", "fresh_chains", "grid_chains",
                     "hash_context", "load_point", "make_chains", "run_sweep", "split_chain"),
                    "sweep"),
    **dict.fromkeys(("RigSystem", "ReferenceSystem", "EngineSystem", "FlowSamples",
                     "system_for"), "system"),
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
