"""Compile pendulab's numerical kernels once, into numba's cache: ``python -m pendulab.warmup``.

The install (``make install``) runs it, so the first ``pendulab run`` and the tests load the
kernels from the cache (about 1 s) instead of compiling them. It compiles what the reference
runs, the analyses and the tests use, each through a run of a fraction of a second: the
integrator kernel with the rig's right-hand side, events and jumps (the spring link's variant,
the analysis path, bilateral and unilateral cable), the diagnostics, the general functions
(the stick-slip law, the m1-m2 rope, the other connections), the tangent equations (general
and the spring link's) and the Lyapunov QR loop. Nothing it computes is kept.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from pendulab.integrator.compile_notice import WARMUP_SECONDS, suppress

SCENARIO = "engine_agreement:quick"
"""A taut spring-linked rig with smooth friction: every compiled path below accepts it."""


def compile_kernels() -> float:
    """Compile (or load from the cache) every kernel listed in the module docstring; returns
    the seconds it took."""
    from pendulab.analysis.rig_lyapunov import rig_spectrum
    from pendulab.backends.reference.backend import integrate_stick_slip, trajectory_from_raw
    from pendulab.integrator.rig import integrate_rig
    from pendulab.scenario import load_scenario

    start = time.perf_counter()
    sc = load_scenario(SCENARIO, {"friction.model": "coulomb_viscous"})
    t = np.linspace(0.0, 0.01, 3)
    trajectory_from_raw(sc, integrate_rig(sc, t), 0.0)
    integrate_rig(sc, t, analysis=True)
    integrate_rig(sc, t, tangents=8)
    integrate_rig(sc, t, tangents=8, analysis=True)  # the continuation's spring-link variant
    ss = load_scenario(SCENARIO, {"friction.model": "stick_slip"})
    trajectory_from_raw(ss, integrate_stick_slip(ss, t, np.asarray(
        integrate_rig(sc, t[:1]).y_final[:8])), 0.0)
    # each run compiles only the kernel variants it uses (kernel.reference_functions): the
    # unilateral cable's jumps are their own; the other connections run on the general
    # functions (the stick-slip run above)
    integrate_rig(sc.replace(**{"rig.cable": "unilateral"}), t)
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
