"""Interactive 3-D view of trajectories in the browser: one self-contained HTML file.

Built with meshcat (three.js): the scene and a keyframe animation are sent to a meshcat
server started locally for the purpose (``127.0.0.1``, nothing leaves the machine), whose
static export (``Visualizer.static_html``) packs the viewer's JavaScript and the scene into
one file. The file opens offline; meshcat's own panel has play, pause, reset and a time slider
(``Animations / default / time``, in s of simulated time from the first sample) and one
visibility checkbox per trajectory.

Every trajectory (any backend; a Trajectory Dataset, see :mod:`pendulab.trajectory`) is drawn
in the rig's plane in its backend's colour (:mod:`pendulab.colors`), several overlaid: the
slider on its rail, the pulleys O1 (fixed) and O2 (on the slider), the cable M -> O1 -> O2 ->
m1 as three straight runs, the m1-m2 link and the masses M, m1, m2. The model frame's Y
points down; the view's z axis points up (z = -Y) and y is the depth (0 in the rig plane).
"""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from pendulab.colors import backend_color
from pendulab.errors import UserError
from pendulab.output import write_text_atomic

__all__ = ["BODIES", "SEGMENTS", "scene_frames", "view3d_html", "write_view3d", "view3d_cli"]

#: the animated bodies: name -> the (x, Y) variables of its position (model frame, m)
BODIES = {"slider": ("X0", None), "O2": ("X0", None), "M": ("xM", "yM"),
          "m1": ("x1", "y1"), "m2": ("x2", "y2")}
#: the animated straight runs: name -> its two end points (names of BODIES or "O1")
SEGMENTS = {"cable_M_O1": ("M", "O1"), "cable_O1_O2": ("O1", "O2"),
            "cable_O2_m1": ("O2", "m1"), "link_m1_m2": ("m1", "m2")}
MIN_FPS, MAX_FPS = 1.0, 240.0
MAX_FRAMES = 20_000  # per trajectory: a file a browser opens in seconds


def check_fps(fps: float) -> float:
    """``fps`` when it is a usable animation rate, else a UserError naming ``--fps``."""
    if not (math.isfinite(fps) and MIN_FPS <= fps <= MAX_FPS):
        raise UserError(f"--fps {fps!r}: must lie in [{MIN_FPS:g}, {MAX_FPS:g}] frames per "
                        "second")
    return fps


def _hex(color: str) -> int:
    return int(color.lstrip("#"), 16)


def _dim(color: int, share: float) -> int:
    """``color`` (0xRRGGBB) with every channel scaled by ``share``."""
    r, g, b = (color >> 16) & 255, (color >> 8) & 255, color & 255
    return (int(r * share) << 16) | (int(g * share) << 8) | int(b * share)


def _points(ds, t: np.ndarray) -> dict[str, np.ndarray]:
    """World points (view frame, m; shape (n, 3)) of every body at times ``t`` (s)."""
    time = np.asarray(ds["time"].values, float)

    def at(name: str | None) -> np.ndarray:
        if name is None:
            return np.zeros(t.size)
        return np.interp(t, time, np.asarray(ds[name].values, float))

    out = {}
    for body, (xv, yv) in BODIES.items():
        out[body] = np.stack([at(xv), np.zeros(t.size), -at(yv)], axis=1)
    # O1 is fixed above M (the cable drops vertically from it): x = xM, on the slider line
    out["O1"] = np.stack([out["M"][:, 0], np.zeros(t.size), np.zeros(t.size)], axis=1)
    return out


def scene_frames(trajectories: Mapping[str, object], fps: float
                 ) -> tuple[np.ndarray, dict[str, dict[str, np.ndarray]]]:
    """The animation's frame times (s from the earliest start, every 1/``fps``) and, per
    trajectory label, every body's view-frame position at those times (held at the last
    sample after a trajectory that ended early)."""
    if not trajectories:
        raise UserError("view3d: no trajectory to show")
    check_fps(fps)
    t0 = min(float(ds["time"].values[0]) for ds in trajectories.values())
    t1 = max(float(ds["time"].values[-1]) for ds in trajectories.values())
    n = int(math.floor((t1 - t0) * fps + 1e-9)) + 1
    if n > MAX_FRAMES:
        raise UserError(f"--fps {fps:g}: {n} frames over {t1 - t0:g} s, more than "
                        f"{MAX_FRAMES}; lower --fps")
    times = t0 + np.arange(n) / fps
    return times - t0, {label: _points(ds, times) for label, ds in trajectories.items()}


def _rotation_y_to(v: np.ndarray) -> np.ndarray:
    """A rotation matrix taking the y axis (meshcat's cylinder axis) onto unit vector v."""
    from meshcat import transformations as tf

    y = np.array([0.0, 1.0, 0.0])
    axis = np.cross(y, v)
    s, c = np.linalg.norm(axis), float(np.dot(y, v))
    if s < 1e-12:
        return np.eye(4) if c > 0 else tf.rotation_matrix(math.pi, [1.0, 0.0, 0.0])
    return tf.rotation_matrix(math.atan2(s, c), axis / s)


def _segment_pose(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    d = b - a
    length = float(np.linalg.norm(d))
    m = _rotation_y_to(d / length) if length > 1e-12 else np.eye(4)
    m[:3, 3] = 0.5 * (a + b)
    return m, max(length, 1e-6)


def _pose(node, pts: dict[str, np.ndarray], bodies, k: int, keyframe: bool = False) -> None:
    """Frame ``k``'s transforms of the bodies and runs under ``node`` (a Visualizer or, with
    ``keyframe``, an animation frame)."""
    from meshcat import transformations as tf

    upright = tf.rotation_matrix(0.5 * math.pi, [1.0, 0.0, 0.0])  # a cylinder's axis along z
    for body in bodies:
        if np.isfinite(pts[body][k]).all():
            m = tf.translation_matrix(pts[body][k])
            node[body].set_transform(m @ upright if body == "M" else m)
    for seg, (a, b) in SEGMENTS.items():
        if not (np.isfinite(pts[a][k]).all() and np.isfinite(pts[b][k]).all()):
            continue
        m, length = _segment_pose(pts[a][k], pts[b][k])
        if keyframe:  # a keyframe's transform is position and quaternion: scale apart
            node[seg].set_transform(m)
            node[seg].set_property("scale", "vector3", [1.0, length, 1.0])
        else:  # the static export applies properties before transforms: scale in the matrix
            node[seg].set_transform(m @ np.diag([1.0, length, 1.0, 1.0]))


def _scene(vis, frames: dict[str, dict[str, np.ndarray]], fps: float) -> None:
    """Objects, materials and the keyframe animation of every trajectory into ``vis``."""
    import meshcat.geometry as g
    from meshcat import transformations as tf
    from meshcat.animation import Animation

    allpts = np.concatenate([p for f in frames.values() for p in f.values()])
    lo, hi = np.nanmin(allpts, axis=0), np.nanmax(allpts, axis=0)
    span = float(max(hi[0] - lo[0], hi[2] - lo[2], 0.1))
    r = 0.015 * span  # body radius: visible at the whole rig's scale
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    rail = g.Box([hi[0] - lo[0] + 4 * r, 0.5 * r, 0.5 * r])
    vis["rig/rail"].set_object(rail, g.MeshLambertMaterial(color=0x777777))
    vis["rig/rail"].set_transform(tf.translation_matrix([0.5 * (lo[0] + hi[0]), 0, r]))
    anim = Animation(default_framerate=fps)
    for label, pts in frames.items():
        color = _hex(backend_color(label.split(" ")[0]))
        # lit from above only, a front view would show the bodies dark: a share glows
        glow = _dim(color, 0.45)
        solid = g.MeshPhongMaterial(color=color, opacity=0.85, emissive=glow)
        thin = g.MeshPhongMaterial(color=color, opacity=0.7, emissive=glow)
        shapes = {"slider": g.Box([4 * r, 2 * r, 1.5 * r]), "O2": g.Cylinder(0.5 * r, r),
                  "M": g.Cylinder(3 * r, 1.2 * r), "m1": g.Sphere(r), "m2": g.Sphere(r)}
        base = vis[label]
        for body, shape in shapes.items():
            if not np.isfinite(pts[body]).all():
                continue
            base[body].set_object(shape, solid)
        base["O1"].set_object(g.Cylinder(0.5 * r, r), solid)
        base["O1"].set_transform(tf.translation_matrix(pts["O1"][0]))
        for seg in SEGMENTS:
            base[seg].set_object(g.Cylinder(1.0, 0.15 * r), thin)
        _pose(base, pts, shapes, 0)  # the first frame before the animation is started
        for k in range(next(iter(pts.values())).shape[0]):
            with anim.at_frame(base, k) as frame:
                _pose(frame, pts, shapes, k, keyframe=True)
    # the orbit camera turns about the world origin: the rig's centre is moved there, and
    # the camera looks at the rig's plane from the front (-y), a little from above
    vis.set_transform(tf.translation_matrix(-0.5 * (lo + hi)))
    vis["/Cameras/default/rotated/<object>"].set_property("position",
                                                          [0.0, 0.1 * span, 0.95 * span])
    # played once on opening; the time slider scrubs it afterwards (meshcat moves the
    # scene from the slider only once the animation has been started)
    vis.set_animation(anim, play=True)


def _legend(frames: Mapping[str, object], duration: float) -> str:
    items = "".join(
        f"<li><span style='background:{backend_color(label.split(' ')[0])}'></span>"
        f"{label}</li>" for label in frames)
    return ("<div id='pendulab-legend' style='position:fixed;left:10px;top:10px;"
            "font:13px sans-serif;background:rgba(255,255,255,.85);padding:6px 10px;"
            "border-radius:4px'><b>pendulab</b> 3-D view, "
            f"{duration:.3g} s (Animations: play, time slider in s)<ul style='list-style:"
            f"none;margin:4px 0 0;padding:0'>{items}</ul><style>#pendulab-legend li span"
            "{display:inline-block;width:12px;height:12px;margin-right:6px;"
            "vertical-align:middle}</style></div>")


def view3d_html(trajectories: Mapping[str, object], *, fps: float = 30.0) -> str:
    """The self-contained HTML page of ``trajectories`` (label -> Trajectory Dataset; a label
    starts with its backend's name, which picks the colour) animated at ``fps`` frames per
    simulated second."""
    import meshcat

    times, frames = scene_frames(trajectories, fps)
    quiet = io.StringIO()
    with contextlib.redirect_stdout(quiet):  # meshcat prints its server's URL
        vis = meshcat.Visualizer()
    proc = vis.window.server_proc
    try:
        _scene(vis, frames, fps)
        html = vis.static_html()
    finally:
        proc.kill()
        proc.wait()
    # meshcat's panel starts closed: open it, so that play and the time slider show
    panel = "<script>viewer.gui.open(); viewer.animator.folder.open();</script>"
    return html.replace("</body>", _legend(frames, float(times[-1])) + panel + "</body>", 1)


def write_view3d(trajectories: Mapping[str, object], path: str | Path, *,
                 fps: float = 30.0) -> Path:
    """Write :func:`view3d_html` to ``path`` (atomically); returns ``path``."""
    return write_text_atomic(path, view3d_html(trajectories, fps=fps))


def _labels(datasets: list[tuple[str, object]]) -> dict[str, object]:
    """Label each trajectory by its backend, numbered where a backend repeats."""
    out: dict[str, object] = {}
    for backend, ds in datasets:
        label, k = backend, 2
        while label in out:
            label, k = f"{backend} ({k})", k + 1
        out[label] = ds
    return out


def view3d_cli(args) -> Path:
    """``pendulab view3d``: trajectory files or a scenario's runs -> one HTML file, whose
    path it returns."""
    if bool(args.trajectories) == bool(args.scenario):
        raise UserError("view3d: give trajectory files or --scenario, not both nor neither")
    check_fps(args.fps)  # before any run
    datasets: list[tuple[str, object]] = []
    if args.scenario:
        from pendulab.registry import backend_names, get_backend
        from pendulab.scenario import load_scenario, parse_overrides

        sc = load_scenario(args.scenario, parse_overrides(args.set))
        names = args.backend.split(",")
        names = backend_names() if "all" in names else names
        for name in names:
            datasets.append((name, get_backend(name).simulate(sc)))
    else:
        from pendulab.trajectory import read_trajectory

        for file in args.trajectories:
            try:
                ds = read_trajectory(file)
            except (OSError, ValueError) as exc:
                raise UserError(f"trajectory '{file}': cannot be read ({exc})") from None
            missing = [v for v in ("time", "X0", "xM", "yM", "x1", "y1", "x2", "y2")
                       if v not in ds.variables]
            if missing:
                raise UserError(f"trajectory '{file}': not a pendulab trajectory (no "
                                f"{', '.join(missing)})")
            datasets.append((str(ds.attrs.get("backend", Path(file).stem)), ds))
    return write_view3d(_labels(datasets), args.output, fps=args.fps)
