"""Nonlinear-dynamics analyses: stroboscopic maps, Poincare sections, orbit diagrams, period
detection, Lyapunov spectra (generic and the rig's compiled variational loop), Kaplan-Yorke
dimension, parameter sweeps and their plots.

Exponent convention for the forced rig: the 8 exponents of the state without a phase variable
(no structural zero exponent), see :data:`EXPONENT_CONVENTION`.
"""

from __future__ import annotations

from .kaplan_yorke import kaplan_yorke_dimension
from .lyapunov import (
    LyapunovResult,
    lyapunov_from_tangent_flow,
    lyapunov_spectrum,
    lyapunov_spectrum_map,
)
from .orbit_diagram import BASIS_TRANSIENT, OrbitContext, orbit_chains, orbit_point, parse_values
from .periods import SetDistance, detect_period, set_distance
from .poincare import (
    STATE_NAMES,
    Hyperplane,
    phase_plane_plot,
    poincare_plot,
    poincare_points_from_events,
)
from .rig_lyapunov import (
    EXPONENT_CONVENTION,
    CheckedSpectrum,
    RigLyapunovResult,
    checked_spectrum,
    rig_spectrum,
)
from .stroboscopic import (
    SectionResult,
    StroboscopicResult,
    forcing_period,
    poincare_section,
    rig_equations,
    stroboscopic_map,
)
from .sweep import (
    Point,
    PointResult,
    StoredPoint,
    SweepError,
    SweepResult,
    collect,
    continuation_chains,
    fresh_chains,
    grid_chains,
    hash_context,
    load_point,
    make_chains,
    run_sweep,
    split_chain,
)

__all__ = [
    "BASIS_TRANSIENT", "EXPONENT_CONVENTION", "STATE_NAMES",
    "CheckedSpectrum", "Hyperplane", "LyapunovResult", "OrbitContext", "Point", "PointResult",
    "RigLyapunovResult", "SectionResult", "SetDistance", "StoredPoint", "StroboscopicResult",
    "SweepError", "SweepResult",
    "checked_spectrum", "collect", "continuation_chains", "detect_period", "forcing_period",
    "fresh_chains", "grid_chains", "hash_context", "kaplan_yorke_dimension", "load_point",
    "lyapunov_from_tangent_flow", "lyapunov_spectrum", "lyapunov_spectrum_map", "make_chains",
    "orbit_chains", "orbit_point", "parse_values", "phase_plane_plot", "poincare_plot",
    "poincare_points_from_events", "poincare_section", "rig_spectrum", "rig_equations",
    "run_sweep", "set_distance", "split_chain", "stroboscopic_map",
]
