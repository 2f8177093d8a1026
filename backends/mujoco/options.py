"""The ``[backends.mujoco]`` options, the accurate set and their translation into the keyword
arguments of :func:`.rig.build_spec`."""

from __future__ import annotations

from typing import Any

from pendulab.options import Option, positive

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")


def _check_integrator(v: str) -> str | None:
    return None if v in INTEGRATORS else "must be one of " + ", ".join(INTEGRATORS)


def _check_solref(v: list) -> str | None:
    if len(v) != 2 or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
        return "expected [time constant (s), damping ratio]"
    if v[0] < 0 or v[1] <= 0:
        return "needs time constant >= 0 (0: 5 timesteps) and damping ratio > 0"
    return None


def _check_solimp(v: list) -> str | None:
    if len(v) != 3 or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
        return "expected [dmin, dmax, width]"
    if not (0 < v[0] <= v[1] < 1 and v[2] > 0):
        return "needs 0 < dmin <= dmax < 1 and width > 0"
    return None


OPTIONS = {
    "timestep": Option(float, 1e-4, positive, "integrator step (s); output times are met "
                                              "exactly by shortening the steps of an interval"),
    "integrator": Option(str, "RK4", _check_integrator, "MuJoCo integrator; only RK4 is high "
                                                        "order"),
    "solref": Option(list, [0.0, 1.0], _check_solref,
                     "[time constant (s), damping ratio] of the cable limit, the rope link and "
                     "the crank closure; time constant 0: 5 timesteps (docs/engines.md)"),
    "link_solref": Option(list, [0.0, 1.0], _check_solref,
                          "[time constant (s), damping ratio] of the m1-m2 rope (connection "
                          "'cable'); time constant 0: 2 timesteps, MuJoCo's stability floor "
                          "(docs/engines.md)"),
    "solimp": Option(list, [0.99, 0.9999, 0.001], _check_solimp,
                     "[dmin, dmax, width (m)] impedance of the same constraints"),
    "tracking_frequency": Option(float, 1000.0, positive,
                                 "natural frequency (rad/s) of the critically damped PD term of "
                                 "the crank's computed force (crank mode; the sine-driven "
                                 "slider is a joint spring)"),
    "iterations": Option(int, 50, positive, "constraint solver iterations"),
    "tolerance": Option(float, 1e-12, positive, "constraint solver tolerance"),
}

#: the options that meet the issue's accuracy targets (< 1e-5 m frictionless, < 2e-5 m with
#: friction and solenoid, crank slider within 1e-5 m of X0 over the 5 s agreement runs)
ACCURATE_OPTIONS: dict[str, Any] = {"timestep": 1e-4, "integrator": "RK4"}

#: timesteps (s) of the refinement study; the finest also estimates the cable floor
TIMESTEPS = (2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5, 1.5625e-5)


def spec_options(opts: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments of :func:`.rig.build_spec` from resolved options."""
    dt = opts["timestep"]
    tc = opts["solref"][0] or 5.0 * dt
    tc_link = opts["link_solref"][0] or 2.0 * dt
    return {"timestep": dt, "integrator": opts["integrator"],
            "solref": (float(tc), float(opts["solref"][1])),
            "link_solref": (float(tc_link), float(opts["link_solref"][1])),
            "solimp": tuple(float(v) for v in opts["solimp"])}
