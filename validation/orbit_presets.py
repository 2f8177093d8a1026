"""Sizes of the engine orbit-diagram comparison (:mod:`.bifurcation`): the omega grid, the
forcing periods per omega, what is recorded, how long the reference settles before the first
omega of each pass, and how many omegas one engine chain continues over.

- ``ci`` (``pendulab validate --check``): 3 omegas over the period-1 range, 8.05, 8.125 and
  8.2 rad/s (at 8.0 and 8.025 the reference itself meets the l1 bound on engine_agreement,
  on both passes), 40 periods, the last 8 recorded. Every engine chain starts from the
  reference's state after 400 settling periods (0.1 s of reference time), so the engine
  begins on the reference's attractor and its own transient is only the small offset
  between the two attractors; a fresh start would need hundreds of engine periods (the old
  CI toy detected period 0 everywhere after 30). 40 periods because a step of 0.075 rad/s
  leaves a transient: on the reference, the last 12 of 24 periods still read period 0 after
  8.05 -> 8.125 and 8.125 -> 8.05, while the last 8 of 40 stay below 0.6 of the detection
  threshold (:func:`pendulab.analysis.periods.recurrence_threshold`) after every step of
  this grid. Few omegas because an engine period costs 0.15-0.4 s
  (MuJoCo/Exudyn ~5, pymunk ~2 simulated s per wall s): 3 omegas x 2 passes x 40 periods x
  3 engines is 560 simulated s, against the single engine's 470 of the toy it replaces.
- ``standard``: 60 omegas over the Fig. 9 range 7.9-8.996 rad/s, 300 periods, the last 100
  recorded, one chain per pass and engine.
- ``full``: the paper's grid of 250 omegas, 8000 periods, the last 100 recorded; engine
  chains of 5 omegas (100 chains per engine over both passes), each starting from the
  reference's state at its first omega, so a cluster runs them side by side.
- ``smoke``: 2 omegas x 12 periods, to see that a cluster runs the comparison at all (and
  what the dask test runs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pendulab.errors import UserError

__all__ = ["OrbitSettings", "PresetError", "PRESETS", "CI", "STANDARD", "FULL", "SMOKE",
           "preset_named", "PERIOD_ONE_RANGE"]

#: The omega range (rad/s) where Fig. 9 shows the period-1 orbit: ``ci`` must find period 1
#: on both sides there.
PERIOD_ONE_RANGE = (8.0, 8.2)


class PresetError(UserError):
    """An unknown ``--preset`` name."""


@dataclass(frozen=True)
class OrbitSettings:
    """omega grid (rad/s, inclusive linspace), forcing periods per omega, recorded periods
    (the last ones), reference settling periods before each pass's first omega, omegas per
    engine chain (0: the whole pass), largest period looked for."""

    omega_start: float
    omega_stop: float
    num: int
    periods: int
    record: int
    settle: int = 400
    chunk: int = 0
    max_period: int = 16
    name: str = "custom"

    def __post_init__(self) -> None:
        if self.num < 1 or not 0 < self.record <= self.periods or self.settle < 0:
            raise ValueError(f"orbit settings: num {self.num}, record {self.record}, periods "
                             f"{self.periods}, settle {self.settle} are inconsistent")

    @property
    def omegas(self) -> np.ndarray:
        return np.linspace(self.omega_start, self.omega_stop, self.num)

    @property
    def chunk_size(self) -> int:
        """Omegas per engine chain."""
        return self.chunk if 0 < self.chunk < self.num else self.num


CI = OrbitSettings(8.05, 8.2, 3, 40, 8, settle=400, name="ci")
STANDARD = OrbitSettings(7.9, 8.996, 60, 300, 100, settle=400, name="standard")
FULL = OrbitSettings(7.9, 8.996, 250, 8000, 100, settle=400, chunk=5, name="full")
SMOKE = OrbitSettings(8.05, 8.2, 2, 12, 6, settle=200, name="smoke")
PRESETS = {s.name: s for s in (CI, STANDARD, FULL, SMOKE)}


def preset_named(name: str) -> OrbitSettings:
    """The preset called ``name`` (``--preset``); :class:`PresetError` names the choices."""
    try:
        return PRESETS[name]
    except KeyError:
        raise PresetError(f"--preset: '{name}' is not a preset (presets: "
                          f"{', '.join(PRESETS)})") from None
