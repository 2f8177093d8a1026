"""Engine speed at the settings that meet the accuracy targets, against the bare engine.

For every multibody engine on the engine-agreement scenario (Fig. 9 rig, 5 s) at its
``ACCURATE_OPTIONS``: simulated seconds per second of pendulab's run (``pendulab.simulate``:
build, step, sample, Trajectory), the same for the bare engine stepping the same model with
the same step and nothing of pendulab's (no callbacks, no user forces, no sampling), their
ratio (pendulab's added cost), and the largest world-position error against the reference.
The reference's own rate is printed for scale.

The machine may be shared: both runs of an engine alternate in the same process, the best of
``--repeat`` counts, and the ratio uses CPU time of this thread (``time.thread_time``), which
waiting for a core does not inflate. Rates are given per CPU second and per wall second.

    python benchmarks/engines_speed.py [--scenario engine_agreement] [--repeat 3]
                                       [--backends mujoco,exudyn,pymunk]

What "bare" is, per engine:

- mujoco: the physics-only model of the run (``prepare(..., physics_only=True)``), one
  ``mj_step(model, data, n)`` over the whole span, no control callback;
- exudyn: the run's system (``build_rig``, with its step sensors) of the scenario without
  friction and coils, ``SolveDynamic`` with the run's settings, no pre-step function;
- pymunk: the run's space with the cable's pre-solve callback removed, ``cpSpaceStep(h)``
  from the run's compiled step loop for as many steps as the run takes (both Richardson
  runs). pymunk has no pulley joint and no user constraint, so the cable is pendulab's force
  element: the bare engine here carries no cable at all, and the ratio is what the cable
  (a compiled pre-solve callback), the samples and the Richardson combination cost.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import pendulab
from pendulab.scenario import Scenario
from pendulab.trajectory import position_error
from pendulab.validation.convergence import accurate_options

ENGINES = ("mujoco", "exudyn", "pymunk")


def _bare_mujoco(sc: Scenario, opts: dict) -> float:
    import mujoco

    from pendulab.backends.mujoco.backend import prepare

    run = prepare(sc, opts, physics_only=True)
    m, d = run.model, run.data
    span = sc.simulation.t_end - sc.simulation.t_start
    n = math.ceil(span / run.timestep - 1e-9)
    m.opt.timestep = span / n
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(None)
    try:
        mujoco.mj_forward(m, d)
        t0 = time.thread_time()
        mujoco.mj_step(m, d, n)
        return time.thread_time() - t0
    finally:
        mujoco.set_mjcb_control(previous)


def _bare_exudyn(sc: Scenario, opts: dict) -> float:
    import exudyn as exu

    from pendulab.backend import initial_vector
    from pendulab.backends.exudyn.backend import IMPLICIT_SOLVERS, simulation_settings
    from pendulab.backends.exudyn.model import build_rig
    from pendulab.models.actuators.shared import ActuatorSet

    plain = sc.replace(**{"friction.model": "none", "coils.enabled": False})
    t0, t1 = plain.simulation.t_start, plain.simulation.t_end
    rig = build_rig(plain, initial_vector(plain), t0, opts, ActuatorSet.from_scenario(plain))
    st, _ = simulation_settings(opts, t0, t1, stiff_rope=plain.rig.connection == "cable")
    st.timeIntegration.solverType = getattr(exu.DynamicSolverType,
                                            IMPLICIT_SOLVERS[opts["solver"]])
    printing = exu.config.printToConsole
    exu.config.printToConsole = False
    try:
        start = time.thread_time()
        rig.mbs.SolveDynamic(st)
        return time.thread_time() - start
    finally:
        exu.config.printToConsole = printing


def _bare_pymunk(sc: Scenario, opts: dict) -> float:
    from pymunk._chipmunk_cffi import ffi, lib

    from pendulab.backend import initial_vector
    from pendulab.backends.pymunk.cable_kernel import advance
    from pendulab.backends.pymunk.chipmunk_raw import address, space_step_address
    from pendulab.backends.pymunk.scene import build_scene

    y0 = initial_vector(sc)
    span = sc.simulation.t_end - sc.simulation.t_start
    h = float(opts["timestep"])
    n_out = int(round(span / sc.simulation.dt_output))
    per_interval = math.ceil(sc.simulation.dt_output / h - 1e-9)
    runs = (1, 2) if opts["richardson"] else (1,)
    total = 0.0
    for substeps in runs:
        scene = build_scene(sc, y0, sc.simulation.t_start,
                            cable_stiffness=opts["cable_stiffness"],
                            cable_damping=opts["cable_damping"], iterations=opts["iterations"])
        # no cable: Chipmunk's own step only, from the run's compiled step loop
        lib.cpConstraintSetPreSolveFunc(scene.groove._constraint, ffi.NULL)
        n = n_out * per_interval * substeps
        t0 = sc.simulation.t_start
        space, step_fn = address(scene.space._space), space_step_address()
        start = time.thread_time()
        advance(step_fn, space, scene.cable.state, scene.cable.p, t0, t0 + span, n, span / n)
        total += time.thread_time() - start
    return total


BARE: dict[str, Callable[[Scenario, dict], float]] = {
    "mujoco": _bare_mujoco, "exudyn": _bare_exudyn, "pymunk": _bare_pymunk}


def _resolved(name: str, sc: Scenario) -> tuple[Scenario, dict]:
    from pendulab.registry import get_backend

    opts = accurate_options(name)
    sc = sc.replace(**{f"backends.{name}.{k}": v for k, v in opts.items()})
    return sc, get_backend(name).check(sc)


def measure(name: str, sc: Scenario, repeat: int) -> dict[str, float]:
    """Best-of-``repeat`` CPU and wall seconds of pendulab's run and of the bare engine."""
    sc, opts = _resolved(name, sc)
    # compilation and caches: a short run first
    pendulab.simulate(sc.replace(**{"simulation.t_end": sc.simulation.t_start + 0.05}),
                      backend=name)
    best = {"cpu": math.inf, "wall": math.inf, "bare_cpu": math.inf}
    ds = None
    for _ in range(repeat):
        c, w = time.thread_time(), time.perf_counter()
        ds = pendulab.simulate(sc, backend=name)
        best["cpu"] = min(best["cpu"], time.thread_time() - c)
        best["wall"] = min(best["wall"], time.perf_counter() - w)
        best["bare_cpu"] = min(best["bare_cpu"], BARE[name](sc, opts))
    best["ds"] = ds
    return best


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="engine_agreement")
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs")
    ap.add_argument("--backends", default=",".join(ENGINES))
    args = ap.parse_args()
    from pendulab import progress

    progress.set_enabled(False)
    base = pendulab.load_scenario(args.scenario)
    sim_s = base.simulation.t_end - base.simulation.t_start
    ref = pendulab.simulate(base, backend="reference")
    fast = base.replace(**{"simulation.rtol": 1.5e-6, "simulation.atol": 1.5e-6,
                           "simulation.integrator": "dopri5"})
    c = time.thread_time()
    pendulab.simulate(fast, backend="reference")
    ref_cpu = time.thread_time() - c
    print(f"{args.scenario}: {sim_s:g} s simulated; errors against the reference at rtol = "
          f"atol = {base.simulation.rtol:g} ({base.simulation.integrator}); reference at "
          f"rtol 1.5e-6 (dopri5): {sim_s / ref_cpu:.0f} sim s per CPU s")
    print(f"{'engine':8s} {'sim s/wall s':>12s} {'sim s/CPU s':>12s} {'bare sim s/CPU s':>17s} "
          f"{'added cost':>10s} {'max pos. error [m]':>19s}  options")
    for name in args.backends.split(","):
        b = measure(name, base, args.repeat)
        text = ", ".join(f"{k}={v}" for k, v in accurate_options(name).items())
        added = b["cpu"] / b["bare_cpu"] - 1.0
        print(f"{name:8s} {sim_s / b['wall']:12.2f} {sim_s / b['cpu']:12.2f} "
              f"{sim_s / b['bare_cpu']:17.2f} {100 * added:9.0f}% "
              f"{position_error(b['ds'], ref):19.2e}  {text}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
