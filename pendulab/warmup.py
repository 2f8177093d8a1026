"""Compile pendulab's numerical kernels once, into numba's cache: ``python -m pendulab.warmup``.

The install (``make install``) runs it, so the first ``pendulab run`` and the tests load the
kernels from the cache (about 1 s) instead of compiling them. It compiles what the reference
runs, the analyses and the tests use, each through a run of a fraction of a second: the
integrator kernels (Dormand-Prince 5(4) and DOP853, one each), the plain variants of the rig's
right-hand side, events, jump and diagnostics (``kernel.plain_class``), the spring link's
variants (its other smooth classes: the slack cable, the coils, LuGre), the analysis path, the
general functions (the stick-slip law, the m1-m2 rope, the other connections) and the rigid
link's tension, the tangent equations (general and the spring link's) and the Lyapunov QR
loop. Nothing it computes is kept.
``tests/test_warmup.py`` checks that every bundled scenario's run gets functions compiled
here.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from pendulab.integrator.compile_notice import WARMUP_SECONDS, suppress

SCENARIO = "engine_agreement:quick"
"""A taut spring-linked rig with smooth friction: every compiled path below accepts it."""
METHODS = ("dop853", "dopri5")
"""The compiled integrator methods (``integrator.dopri.METHODS``: one kernel each)."""


def compile_kernels() -> float:
    """Compile (or load from the cache) every kernel listed in the module docstring; returns
    the seconds it took."""
    from pendulab.analysis.rig_lyapunov import rig_spectrum
    from pendulab.backends.reference.backend import integrate_stick_slip, trajectory_from_raw
    from pendulab.integrator.rig import integrate_rig
    from pendulab.scenario import load_scenario

    start = time.perf_counter()
    t = np.linspace(0.0, 0.01, 3)
    for method in METHODS:  # the plain variants, each integrator kernel
        sc = load_scenario(SCENARIO, {"friction.model": "coulomb_viscous",
                                      "simulation.integrator": method})
        trajectory_from_raw(sc, integrate_rig(sc, t), 0.0)
    integrate_rig(sc, t, analysis=True)
    integrate_rig(sc, t, tangents=8)
    integrate_rig(sc, t, tangents=8, analysis=True)  # the continuation's spring-link variant
    # the spring variants (the spring link's other smooth classes: here the slack cable)
    slack = sc.replace(**{"rig.cable": "unilateral"})
    trajectory_from_raw(slack, integrate_rig(slack, t), 0.0)
    # the general functions (each run compiles only the kernel variants it uses,
    # kernel.reference_functions): the stick-slip law, the rope, the other connections
    ss = load_scenario(SCENARIO, {"friction.model": "stick_slip"})
    trajectory_from_raw(ss, integrate_stick_slip(ss, t, np.asarray(
        integrate_rig(sc, t[:1]).y_final[:8])), 0.0)
    rod = load_scenario(SCENARIO, {"rig.connection": "cable"})
    trajectory_from_raw(rod, integrate_rig(rod, t), 0.0)  # and the rigid link's tension
    rig_spectrum(sc, t_total=0.02, dt=0.01, transient=0.0, n_exponents=2, n_blocks=1)
    return time.perf_counter() - start


def main() -> int:
    print(f"compiling pendulab's numerical kernels (once, about {WARMUP_SECONDS} s) ...",
          flush=True)
    suppress()
    seconds = compile_kernels()
    print(f"kernels ready in numba's cache ({seconds:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
