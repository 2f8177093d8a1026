"""Many independent MuJoCo runs of one scenario over the same interval, on threads: the
finite-difference columns of a period map's monodromy (9 one-period runs), an orbit diagram's
omegas, any ensemble.

Each run is exactly the backend's own run (:func:`.backend.prepare` and
:func:`.backend.stepped` on the output grid [t0, t0 + duration]: its model built from its
start state, the same stepping and bound checks), so a state equals the last sample of
``pendulab.simulate(..., t_eval=[t0, t0 + duration], initial_state=y)`` to the bit; what is
left out is the Trajectory (xarray, energy, provenance: ~6 ms of a ~80 ms one-period run).
``mj_step`` releases the GIL and the native control callback (:mod:`.native_control`) runs
without it, so ``nthread`` Python threads step side by side; the models are built first, in
the calling thread (~3 ms a run). In crank mode the control callback is a Python object per
run and MuJoCo's callback is process-global, so those runs go one after another.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pendulab.backend import initial_vector, l1_bound
from pendulab.models import geometry
from pendulab.scenario import Scenario

from .backend import MujocoBackend, Run, prepare, stepped

__all__ = ["BatchRuns", "run_batch"]


@dataclass(frozen=True)
class BatchRuns:
    """End states of a batch.

    states: (N, 8) [l1, l2, phi1, phi2, l1', l2', phi1', phi2'] (m, rad, m/s, rad/s) at
    t0 + duration; NaN rows where a run did not complete. status: per run, "completed" or why
    it ended (an l1 bound, "diverged", "budget_exceeded").
    """

    states: np.ndarray
    status: tuple[str, ...]

    @property
    def completed(self) -> np.ndarray:
        """(N,) bool: which runs reached t0 + duration."""
        return np.array([s == "completed" for s in self.status], dtype=bool)


def _end(run: Run, times: np.ndarray) -> tuple[np.ndarray, str]:
    """(end 8-state, status) of one prepared run stepped over ``times``."""
    got = stepped(run, times, lambda t: False)
    rig = run.scenario.rig
    end = np.full(8, np.nan)
    if got.status != "completed":
        return end, got.status
    y = geometry.generalized_state(got.world, rig.l20)[-1]
    # the bound check the Trajectory makes on the generalized l1 (pendulab.backend)
    w = got.world
    why = l1_bound(float(y[0]), float(w.yM[-1]), float(w.X0[-1]), bool(got.slack[-1]), rig)
    return (end, why) if why else (y, "completed")


def run_batch(scenario: Scenario, states: ArrayLike, t0: float, duration: float, *,
              nthread: int = 2) -> BatchRuns:
    """Run ``scenario`` on MuJoCo from each row of ``states`` ((N, 8), the 8-state as
    ``initial_state``) at time ``t0`` (s) for ``duration`` (s, > 0), on ``nthread`` threads;
    the end states in input order (see the module docstring)."""
    opts = MujocoBackend().check(scenario)  # refusals and options, before any work
    y = np.asarray(states, dtype=float)
    if y.ndim != 2 or y.shape[1] != 8:
        raise ValueError(f"states: expected shape (N, 8), got {np.shape(states)}")
    if not duration > 0:
        raise ValueError(f"duration = {duration}: must be > 0 s")
    times = np.array([float(t0), float(t0) + float(duration)])
    # every model is built before any steps: compiling unsets the process-global callback
    # for its forward pass (rig.compile_spec), which would leave a stepping thread without
    runs = [prepare(scenario, opts, initial_state=initial_vector(scenario, row),
                    t0=float(t0), physics_only=True) for row in y]
    previous = mujoco.get_mjcb_control()
    try:
        if scenario.excitation.kind == "crank" or nthread <= 1:
            results = []
            for run in runs:  # the crank's callback is a Python object per run
                mujoco.set_mjcb_control(run.callback)
                results.append(_end(run, times))
        else:
            # one callback for all threads: the native one reads each run's own mjData
            mujoco.set_mjcb_control(runs[0].callback if runs else None)
            with ThreadPoolExecutor(max_workers=int(nthread)) as pool:
                results = list(pool.map(lambda run: _end(run, times), runs))
    finally:
        mujoco.set_mjcb_control(previous)
    return BatchRuns(np.array([r[0] for r in results]).reshape(len(runs), 8),
                     tuple(r[1] for r in results))
