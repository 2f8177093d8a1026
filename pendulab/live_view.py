"""``pendulab view``: the rig in MuJoCo's interactive viewer with pendulab's forces.

The physics is the MuJoCo backend's own prepared run (:func:`pendulab.backends.mujoco.backend.
prepare`): its model, its initial state and its control callback (the slider's or crank's
computed force, the solenoid on M, the tension-dependent pulley friction), stepped by the same
:meth:`Run.advance` the backend uses between output samples. This module only drives that run
frame by frame at wall-clock pace and hands each state to ``mujoco.viewer`` (passive mode, so
the stepping stays ours and the callback stays installed). Without a display it says so in one
line (:class:`NoDisplayError`, exit 2).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from pendulab.errors import UserError

__all__ = ["NoDisplayError", "LiveRun", "display_available", "live_run", "drive", "view"]

#: simulated time (s) between two viewer frames: 60 frames per second at real-time speed
FRAME_DT = 1.0 / 60.0


class NoDisplayError(UserError):
    """No screen to open MuJoCo's viewer on."""


def display_available(environ: dict[str, str] | None = None,
                      platform: str | None = None) -> bool:
    """Whether a window can open: an X11 or Wayland display on Linux; always on macOS and
    Windows (their window systems need no variable)."""
    env = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if not platform.startswith("linux"):
        return True
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


@dataclass
class LiveRun:
    """A MuJoCo backend run being stepped live: ``run`` is the backend's prepared
    :class:`~pendulab.backends.mujoco.backend.Run`; ``status`` becomes a Trajectory status
    (``diverged``, an l1 bound) when the motion has to stop there."""

    run: object
    t_end: float
    status: str = "running"
    times: list[float] = field(default_factory=list)

    @property
    def time(self) -> float:
        return float(self.run.data.time)

    def world(self) -> dict[str, float | None]:
        """The current world state (model frame, Y down; m): see ``read_world``."""
        from pendulab.backends.mujoco.backend import read_world

        return read_world(self.run)

    def step(self, dt: float) -> bool:
        """Advance ``dt`` (s) of simulated time, not past the scenario's end; False once the
        run has ended (its duration reached, diverged or at an l1 bound)."""
        from pendulab.backend import l1_bound
        from pendulab.backends.mujoco.backend import cable_tension

        if self.status != "running":
            return False
        target = min(self.time + dt, self.t_end)
        self.run.advance(target)
        if self.run.diverged():
            self.status = "diverged"
            return False
        w = self.world()
        slack = not cable_tension(self.run.model, self.run.data) > 0.0
        why = l1_bound(math.hypot(w["x1"] - w["X0"], w["y1"]), w["yM"], w["X0"], slack,
                       self.run.scenario.rig)
        if why:
            self.status = why
            return False
        self.times.append(target)
        if target >= self.t_end - 1e-12:
            self.status = "completed"
            return False
        return True


@contextlib.contextmanager
def live_run(scenario) -> Iterator[LiveRun]:
    """The backend's prepared run for ``scenario`` (its options resolved as the backend
    resolves them, the same initial state and start time), with pendulab's control callback
    installed as ``mujoco.mjcb_control`` for the block and the previous one restored after."""
    import mujoco

    from pendulab.backend import initial_vector, output_times
    from pendulab.backends.mujoco.backend import prepare
    from pendulab.registry import get_backend

    opts = get_backend("mujoco").check(scenario)  # refusals and options as the backend's run
    times = output_times(scenario)
    run = prepare(scenario, opts, initial_state=initial_vector(scenario), t0=float(times[0]))
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(run.forces)
    try:
        mujoco.mj_forward(run.model, run.data)
        yield LiveRun(run, float(times[-1]))
    finally:
        mujoco.set_mjcb_control(previous)


def drive(live: LiveRun, *, sync: Callable[[], None], is_running: Callable[[], bool],
          frame_dt: float = FRAME_DT, frames: int | None = None, speed: float | None = 1.0,
          clock: Callable[[], float] = time.perf_counter,
          sleep: Callable[[float], None] = time.sleep) -> int:
    """Step ``live`` one frame of ``frame_dt`` (s, simulated) at a time and ``sync()`` the
    viewer after each, while ``is_running()`` and for at most ``frames`` frames. ``speed``
    paces the frames to the wall clock (simulated seconds per wall second; None: as fast as
    it steps). With ``frames`` None the viewer stays open, synced and idle, after the run
    ended, until it is closed. Returns the number of frames stepped."""
    stepped = 0
    wall0, sim0 = clock(), live.time
    while is_running() and (frames is None or stepped < frames):
        if live.step(frame_dt):
            stepped += 1
        elif frames is not None:
            break
        sync()
        if speed is not None:
            ahead = (live.time - sim0) / speed - (clock() - wall0)
            sleep(max(ahead, 0.0) if live.status == "running" else frame_dt)
    return stepped


def view(scenario, *, speed: float = 1.0, frames: int | None = None) -> str:
    """Open MuJoCo's viewer on ``scenario`` with pendulab's forces and run it at ``speed``
    times real time until the window is closed (or, with ``frames``, for that many frames
    of :data:`FRAME_DT` x ``speed`` s, then close it); returns the run's status then
    ("running" when closed before the scenario's end). Raises :class:`NoDisplayError` where
    no window can open."""
    if not display_available():
        raise NoDisplayError("no display to open MuJoCo's viewer on (DISPLAY and "
                             "WAYLAND_DISPLAY are unset): run it on a desktop, or use "
                             "'pendulab render' for a video or 'pendulab view3d' for a "
                             "browser view")
    if not (math.isfinite(speed) and 0.01 <= speed <= 100.0):
        raise UserError(f"--speed {speed!r}: must lie in [0.01, 100] (times real time)")
    # the viewer opens a GLFW window: an off-screen GL backend chosen for rendering (EGL,
    # OSMesa) must not leak into it
    os.environ.pop("MUJOCO_GL", None)
    import mujoco.viewer

    with live_run(scenario) as live:
        try:
            handle = mujoco.viewer.launch_passive(live.run.model, live.run.data)
        except Exception as exc:  # GLFW cannot open a window on this display
            raise NoDisplayError(f"MuJoCo's viewer cannot open a window here "
                                 f"({type(exc).__name__}: {exc})") from None
        with handle:
            drive(live, sync=handle.sync, is_running=handle.is_running,
                  frame_dt=FRAME_DT * speed, speed=speed, frames=frames)
    return live.status


def frame_positions(live: LiveRun) -> np.ndarray:
    """M, m1 and m2's world positions now (m, model frame): rows xM, yM, x1, y1, x2, y2
    (NaN for m2 without it), what the viewer draws and the backend records."""
    w = live.world()
    return np.array([np.nan if w[k] is None else float(w[k])
                     for k in ("xM", "yM", "x1", "y1", "x2", "y2")])
