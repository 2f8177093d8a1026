"""A scenario packed into the flat float64 vector that compiled kernels read.

The layout is fixed by the index constants below; :func:`pack` is the only writer. The
solenoid force enters as a cubic-spline table of the full-current force over M's position
(any solenoid model, even the exact off-axis integral, costs the kernel one spline lookup),
scaled by the switched current fraction i(t)/I.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# physical parameters, in models.derivation.PARAM_NAMES order
M, M1, M2, L20, K, C, G, S, LN, D1, D2, ND, CS = range(13)
CONNECTION = 13  # 0 spring, 1 cable, 2 none
FRICTION = 14  # the friction law's code: one of the FRICTION_* constants below
MU1, MU2, EPS = 15, 16, 17
EXC_KIND = 18
EXC_PRM = 19  # 11 slots: 19..29
N_EXC_PRM = 11
COILS_ON = 30
SWITCHING = 31  # 0 none, 1 square
SW_PERIOD, SW_DUTY, SW_TAU = 32, 33, 34
COIL_CENTER = 35
TABLE_X0, TABLE_DX, TABLE_N = 36, 37, 38
CABLE_UNILATERAL = 39
LUGRE_SIGMA0, LUGRE_SIGMA1, LUGRE_VS, LUGRE_STATIC = 40, 41, 42, 43
IDX_YM = 44  # state index of yM (slack mode), -1 when the cable is bilateral
IDX_Z = 45  # state index of the first LuGre bristle state, -1 without LuGre
N_STATE = 46
SECTION_ON, SECTION_DIR, SECTION_OFFSET = 47, 48, 49
SECTION_NORMAL = 50  # 8 slots: 50..57
LINK_STIFFNESS = 58
# exact stick-slip: 1 when both pulleys see the same sliding speed (cable_speed "paper", or no
# slider motion), so they stick and slip together
SS_LINKED = 59
# 1 (set by pendulab.integrator.rig for the analyses, never by pack): the smooth taut path of the
# orbit diagrams, see models.kernel.rhs_analysis
ANALYSIS_PATH = 60
# l1's lower bound (m): the moving pulley's radius plus m1's radius (scenario Rig.l1_min)
L1_MIN = 61
# 1 when the m1-m2 link of connection "cable" is a rope (rig.link = "unilateral"): it goes slack
# (mode LINK_SLACK of models.kernel) when its tension falls through 0
LINK_UNILATERAL = 62
TABLE = 64  # spline coefficients start here: 4 per interval

CONNECTION_CODES = {"spring": 0, "cable": 1, "none": 2}

# Friction laws: the code p[FRICTION] holds. The compiled kernel branches on these names
# (models/kernel.py: friction_coefficients for the smooth laws, accelerations / events / jump
# for the event-switched stick-slip law); a new law gets a constant here, its compiled
# functions in models/friction/, and its branch there.
FRICTION_NONE = 0.0
FRICTION_COULOMB_VISCOUS = 1.0  # mu tanh(v / eps): smooth right-hand side
FRICTION_STICK_SLIP = 2.0  # exact stick / slip modes switched by events
FRICTION_LUGRE = 3.0  # one bristle state per pulley (IDX_Z)
FRICTION_CODES = {"none": FRICTION_NONE, "coulomb_viscous": FRICTION_COULOMB_VISCOUS,
                  "stick_slip": FRICTION_STICK_SLIP, "lugre": FRICTION_LUGRE}

# solenoid table: force (N) tabulated over x = yM - center in [-X, X]; beyond it F ~ 0
TABLE_HALF_WIDTH = 0.4
TABLE_POINTS = 4001


@dataclass(frozen=True)
class Packed:
    """The kernel vector and the state size it implies."""

    p: np.ndarray
    n_state: int


def solenoid_table(scenario) -> tuple[float, float, np.ndarray]:
    """(x_min, dx, coefficients[4, n-1]) of the full-current pair force (N) over x (m)."""
    from scipy.interpolate import CubicSpline

    from pendulab.models.actuators.solenoid import SolenoidPair

    pair = SolenoidPair.from_scenario(scenario)
    x = np.linspace(-TABLE_HALF_WIDTH, TABLE_HALF_WIDTH, TABLE_POINTS)
    F = np.asarray(pair.static_force(x), dtype=float)
    spline = CubicSpline(x, F, bc_type="natural")
    return float(x[0]), float(x[1] - x[0]), np.ascontiguousarray(spline.c)


def pack(scenario, section=None) -> Packed:
    """The kernel parameter vector of a scenario (and an optional Poincare hyperplane)."""
    r, f, e, co = scenario.rig, scenario.friction, scenario.excitation, scenario.coils
    head = np.zeros(TABLE)
    head[[M, M1, M2, L20, K, C, G, S, LN]] = [r.M, r.m1, r.m2, r.l20, r.k, r.c, r.g, r.s, r.Ln]
    head[D1], head[D2] = f.d
    head[ND] = 1.0 if f.normal_tension == "dynamic" else 0.0
    head[CS] = 1.0 if f.cable_speed == "per_pulley" else 0.0
    head[CONNECTION] = CONNECTION_CODES[r.connection]
    head[FRICTION] = FRICTION_CODES[f.model]
    head[MU1], head[MU2] = f.mu
    head[EPS] = f.eps
    head[LINK_STIFFNESS] = r.link_cable_stiffness
    head[L1_MIN] = r.l1_min
    head[LINK_UNILATERAL] = 1.0 if (r.connection == "cable" and r.link == "unilateral") else 0.0
    from pendulab.models.actuators.excitation import excitation_from_scenario

    kind, prm = excitation_from_scenario(scenario).kernel_params()
    head[EXC_KIND] = kind
    head[EXC_PRM:EXC_PRM + len(prm)] = prm
    head[LUGRE_SIGMA0], head[LUGRE_SIGMA1] = f.sigma0, f.sigma1
    head[LUGRE_VS], head[LUGRE_STATIC] = f.stribeck_speed, f.static_ratio
    no_slider = e.kind == "none" or (e.kind == "sine" and e.f0 == 0.0)
    head[SS_LINKED] = 1.0 if (head[CS] == 0.0 or no_slider) else 0.0
    n = 8
    head[IDX_YM] = -1
    head[IDX_Z] = -1
    if r.cable == "unilateral":
        head[CABLE_UNILATERAL] = 1
        head[IDX_YM] = n
        n += 2
    if f.model == "lugre":
        head[IDX_Z] = n
        n += 2
    head[N_STATE] = n
    if section is not None:
        normal = np.zeros(8)
        normal[: len(section.normal)] = section.normal
        head[SECTION_ON] = 1
        head[SECTION_DIR] = section.direction
        head[SECTION_OFFSET] = section.offset
        head[SECTION_NORMAL:SECTION_NORMAL + 8] = normal
    table = np.zeros(0)
    if co.enabled and co.current > 0:
        x0, dx, c = solenoid_table(scenario)
        head[COILS_ON] = 1
        head[COIL_CENTER] = co.center
        head[TABLE_X0], head[TABLE_DX], head[TABLE_N] = x0, dx, c.shape[1]
        head[SWITCHING] = 1 if co.switching == "square" else 0
        head[SW_PERIOD], head[SW_DUTY] = co.period, co.duty
        head[SW_TAU] = co.coil.inductance / co.coil.resistance
        table = c.T.ravel()  # row i: the 4 coefficients of interval i
    return Packed(np.concatenate([head, table]), n)
