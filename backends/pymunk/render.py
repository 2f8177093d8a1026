"""Off-screen video of a scenario on the pymunk rig, drawn by pymunk's own matplotlib utility.

    from pendulab.backends.pymunk.render import render_pymunk
    render_pymunk("engine_agreement", "rig.mp4", fps=30, size=(640, 480), seconds=5)

The scenario is simulated once on the pymunk backend at the frame times; each frame then puts
the bodies of a space built with drawing shapes (non-colliding circles, the slider rail) at
the run's positions and draws its shapes with ``pymunk.matplotlib_util.DrawOptions`` (M, m1,
m2, the pulleys, the slider rail); the m1-m2 link, M's guide and the cable M -> O1 -> O2 -> m1
are drawn as lines (Chipmunk sizes its spring and joint drawings in pixels, and the cable is a
force element, not a pymunk constraint). The y axis is
inverted: the space uses the model frame (Y down), so gravity points down on screen too.
The picture speaks the MuJoCo video's language: the colours of :mod:`pendulab.rig_colors`
(green slider, red m1, blue m2, yellow M, copper coils, the dark stand on a light backdrop),
the masses as steel spheres of their mass, the pulleys and coils at their stated sizes, and a
frame that holds the whole rig over the whole run.
No GL context is needed (matplotlib's Agg backend).
"""

from __future__ import annotations

import time as _time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from pendulab.errors import UserError
from pendulab.output import atomic_path
from pendulab.rig_colors import PULLEY_RADIUS, rgb01, rgba255, sphere_radius
from pendulab.scenario import Scenario


class RenderError(UserError):
    """A user error in rendering (bad size, fps or duration)."""


def _scenario(scenario: Scenario | str) -> Scenario:
    if isinstance(scenario, str):
        from pendulab.scenario import load_scenario

        return load_scenario(scenario)
    return scenario


def _draw_options(base: type, ax, scale: float):
    """pymunk's matplotlib DrawOptions with its dots scaled from pixels to metres.

    Chipmunk sizes the dots of constraint anchors in pixels, which the matplotlib utility
    draws as circles of that radius in data units (metres here: they would fill the frame).
    The utility is deprecated in pymunk 7 (its warning is silenced here) and pygame is not a
    dependency of pendulab.
    """

    class _Options(base):
        def draw_dot(self, size, pos, color):
            super().draw_dot(size * scale * 0.5, pos, color)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return _Options(ax)


def _dress_shapes(scene, radius: dict[str, float]) -> None:
    """Colour and size the scene's drawing shapes as in the MuJoCo video: the masses as steel
    spheres of their mass (radius in m), in their marker colours; pulleys and rail steel."""
    parts = {id(scene.M): "M", id(scene.m1): "m1", id(scene.slider): "slider"}
    if scene.m2 is not None:
        parts[id(scene.m2)] = "m2"
    import pymunk

    for shape in scene.space.shapes:
        part = parts.get(id(shape.body), "steel")
        if isinstance(shape, pymunk.Circle):
            shape.unsafe_set_radius(radius.get(part, PULLEY_RADIUS))
        else:  # the rail: 8 mm thick as in rig.xml
            shape.unsafe_set_radius(0.008)
        shape.color = rgba255(part if part in radius else "steel")


def _draw_stand(ax, sc: Scenario, post_l: float, post_r: float, depth: float) -> None:
    """The stand (beam, posts, floor), M's guide and the two coils (model frame, m)."""
    from matplotlib.patches import Rectangle

    frame = rgb01("frame")
    ax.add_patch(Rectangle((post_l - 0.02, -0.08), post_r - post_l + 0.04, 0.04, color=frame,
                           zorder=0))
    for x in (post_l, post_r):
        ax.add_patch(Rectangle((x - 0.02, -0.08), 0.04, depth + 0.08, color=frame, zorder=0))
    ax.add_patch(Rectangle((post_l - 0.1, depth), post_r - post_l + 0.2, 0.04, color=frame,
                           zorder=0))
    s, co = sc.rig.s, sc.coils
    ax.plot([-s, -s], [0.0, depth], color=frame, lw=0.6, zorder=0)
    for sign in (-1.0, 1.0):
        yc = co.center + sign * co.distance / 2
        ax.add_patch(Rectangle((-s - co.coil.outer_radius, yc - co.coil.length / 2),
                               2 * co.coil.outer_radius, co.coil.length,
                               color=rgb01("copper"), zorder=1))


def render_pymunk(scenario: Scenario | str, path: str | Path, fps: float = 30.0,
                  size: tuple[int, int] = (640, 480),
                  seconds: float | None = None) -> dict[str, Any]:
    """Simulate ``scenario`` on pymunk and write an H.264 mp4 (``path``) of it.

    Frames at t0 + k / fps (s), k = 0 .. round(seconds * fps) - 1; ``seconds`` defaults to the
    scenario's duration. ``size`` is (width, height) in pixels. Returns a summary: video path,
    frames written, fps, size, status of the run, wall times (s). The file is written to a
    temporary name first and renamed: no partial output on failure.
    """
    import imageio.v2 as imageio
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import pymunk.matplotlib_util

    from .backend import PymunkBackend
    from .scene import build_scene

    sc = _scenario(scenario)
    width, height = (int(v) for v in size)
    if width < 16 or height < 16 or width % 2 or height % 2:
        raise RenderError(f"size = {size!r}: expected even width and height >= 16 pixels")
    if not fps > 0:
        raise RenderError(f"fps = {fps!r}: must be > 0")
    t0 = sc.simulation.t_start
    duration = (sc.simulation.t_end - t0) if seconds is None else float(seconds)
    n_frames = int(round(duration * fps))
    if n_frames < 1:
        raise RenderError(f"seconds = {seconds!r}: gives no frame at {fps} fps")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    start = _time.perf_counter()
    t_frames = t0 + np.arange(n_frames) / fps
    traj = PymunkBackend().simulate(sc, t_eval=t_frames if n_frames > 1 else None)
    t_sim = _time.perf_counter() - start

    r = sc.rig
    y0 = np.array([float(traj[v].values[0]) for v in
                   ("l1", "l2", "phi1", "phi2", "l1_dot", "l2_dot", "phi1_dot", "phi2_dot")])
    dpi = 100
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi,
                     facecolor=rgb01("backdrop"))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    co = sc.coils
    radius = {"M": sphere_radius(r.M), "m1": sphere_radius(r.m1), "m2": sphere_radius(r.m2)}
    coil_bottom = co.center + co.distance / 2 + co.coil.length / 2
    x_hi_run = float(np.nanmax(np.r_[traj.x1.values, traj.x2.values]))
    y_hi_run = float(np.nanmax(np.r_[traj.yM.values, traj.y1.values, traj.y2.values]))
    # the stand as in the MuJoCo video: posts 0.3 m outside O1 and past the pendulum's reach
    post_l = -r.s - 0.3
    post_r = max(0.5, abs(sc.excitation.f0) + 0.4, x_hi_run + radius["m2"] + 0.1)
    depth = max(1.0, y_hi_run + 2 * radius["M"] + 0.1, coil_bottom + 0.1)
    pad = 0.04 * (depth + 0.1)
    x_lo, x_hi = post_l - 0.02 - pad, post_r + 0.02 + pad
    y_lo, y_hi = -0.1 - pad, depth + 0.06 + pad
    # equal scale in x and y, the larger span decides
    scale = max((x_hi - x_lo) / width, (y_hi - y_lo) / height)
    cx, cy = 0.5 * (x_lo + x_hi), 0.5 * (y_lo + y_hi)
    xlim = (cx - 0.5 * scale * width, cx + 0.5 * scale * width)
    ylim = (cy + 0.5 * scale * height, cy - 0.5 * scale * height)  # inverted: Y down
    scene = build_scene(sc, y0, float(traj.time.values[0]), cable_stiffness=1e8,
                        cable_damping=0.0, with_shapes=True, shape_radius=PULLEY_RADIUS)
    _dress_shapes(scene, radius)
    line_px = max(1.0, 72.0 / dpi)  # points per pixel: lines at least 1 px wide
    written = 0
    t_draw = 0.0
    with atomic_path(path, suffix=".mp4") as tmp:
        writer = imageio.get_writer(str(tmp), format="FFMPEG", fps=fps, codec="libx264",
                                    pixelformat="yuv420p", macro_block_size=1, quality=8)
        try:
            options = _draw_options(pymunk.matplotlib_util.DrawOptions, ax, scale)
            # Chipmunk draws springs as a zigzag sized in pixels (metres here): shapes only,
            # the link and the cable are drawn below as lines
            options.flags = pymunk.SpaceDebugDrawOptions.DRAW_SHAPES
            for k in range(traj.time.size):
                a = _time.perf_counter()
                X0 = float(traj.X0.values[k])
                scene.slider.position = (X0, 0.0)
                scene.M.position = (-r.s, float(traj.yM.values[k]))
                scene.m1.position = (float(traj.x1.values[k]), float(traj.y1.values[k]))
                if scene.m2 is not None:
                    scene.m2.position = (float(traj.x2.values[k]), float(traj.y2.values[k]))
                for body in (scene.slider, scene.M, scene.m1, scene.m2):
                    if body is not None:
                        # shapes draw from their cached transforms, refreshed by a step or this
                        scene.space.reindex_shapes_for_body(body)
                ax.clear()
                ax.set_xlim(*xlim)
                ax.set_ylim(*ylim)
                ax.set_aspect("equal")
                ax.axis("off")
                _draw_stand(ax, sc, post_l, post_r, depth)
                scene.space.debug_draw(options)
                ax.plot([-r.s, -r.s, X0, scene.m1.position.x],
                        [scene.M.position.y, 0.0, 0.0, scene.m1.position.y],
                        color=rgb01("cable"), lw=line_px,
                        ls="--" if traj.slack.values[k] else "-")
                if scene.m2 is not None:
                    ax.plot([scene.m1.position.x, scene.m2.position.x],
                            [scene.m1.position.y, scene.m2.position.y], color=rgb01("link"),
                            lw=(2.0 if r.connection == "spring" else 1.0) * line_px)
                ax.text(0.02, 0.02, f"t = {traj.time.values[k]:6.3f} s   pymunk",
                        transform=ax.transAxes, va="bottom", family="monospace", fontsize=9,
                        color="white", bbox={"facecolor": (0.16, 0.16, 0.16), "pad": 3,
                                             "edgecolor": "none"})
                fig.canvas.draw()
                frame = np.asarray(fig.canvas.buffer_rgba())[:, :, :3]
                writer.append_data(np.ascontiguousarray(frame))
                written += 1
                t_draw += _time.perf_counter() - a
        finally:
            writer.close()
            plt.close(fig)
    return {"video": path, "frames": written, "n_frames": n_frames, "fps": fps,
            "size": (width, height), "status": str(traj.attrs["status"]),
            "wall_time": _time.perf_counter() - start, "simulate_time": t_sim,
            "draw_time": t_draw}
