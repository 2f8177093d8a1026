"""Off-screen video of a scenario on the MuJoCo rig: ``pendulab render SCENARIO -o rig.mp4``.

Rendering needs an off-screen OpenGL context: EGL first (``MUJOCO_GL=egl``; on a machine
without a GPU, Mesa's software rasteriser behind EGL works), OSMesa as the fallback. When
neither can be created the error names the missing system library and its Debian package.

Cameras (``rig.xml``, framed by :mod:`.rig` from the run's extent): ``front`` (default)
holds the whole rig (stand, rail, slider, both pulleys, the cable, m1, m2, M and both coils)
for the whole motion; in a frame wider than the rig it stands at the left and the right part
shows two close-ups, ``pendulum`` and ``coils`` (M in its solenoid pair), drawn without
markers. ``wide`` is a three-quarter view of the whole rig from above; ``pendulum`` and
``coils`` can also be rendered on their own. :func:`body_pixel_extents` measures where each
part lies in the ``front`` image over a run.

With ``markers=True`` the fixed camera ``front`` (perpendicular to the rig plane, so the
projection is a pure pinhole) also gives the vision round trip its ground truth, next to the
video: ``<stem>.calibration.toml`` (the ``[camera]`` table of
:mod:`pendulab.vision.calibration`) and ``<stem>.truth.csv`` (per frame: time, the true model
positions and the projected pixel centres of the slider, m1 and m2 markers).
"""

from __future__ import annotations

import os

# MuJoCo picks its GL platform when it is first imported: ask for EGL before that happens.
os.environ.setdefault("MUJOCO_GL", "egl")

import ctypes.util  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time as _time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from pendulab.errors import UserError  # noqa: E402
from pendulab.output import atomic_path, write_text_atomic  # noqa: E402
from pendulab.scenario import Scenario  # noqa: E402

#: system libraries behind each off-screen platform and the Debian packages that provide them
GL_LIBRARIES = {
    "egl": ("EGL", "libEGL.so.1", "libegl1 libegl-mesa0 libgl1-mesa-dri"),
    "osmesa": ("OSMesa", "libOSMesa.so", "libosmesa6"),
}
#: marker geoms of rig.xml (group 2) and the vision roles they stand for
MARKER_BODIES = {"slider": "slider", "m1": "m1", "m2": "m2"}
MARKER_GROUP = 2


class RenderError(UserError):
    """A user error in rendering (bad size, fps, camera) or a missing GL library."""


# ---------------------------------------------------------------------------------------------
# the GL context


def _select_pyopengl(platform: str) -> None:
    """Point PyOpenGL at ``platform``; it fixes its platform when first imported, so a
    previous choice (a failed EGL attempt) is forgotten first."""
    if os.environ.get("PYOPENGL_PLATFORM", "") == platform:
        return
    os.environ["PYOPENGL_PLATFORM"] = platform
    for name in list(sys.modules):
        if (name == "OpenGL" or name.startswith("OpenGL.")
                or name.startswith(("mujoco.egl", "mujoco.osmesa"))):
            del sys.modules[name]


def _make_context(platform: str, width: int, height: int):
    lib, soname, _ = GL_LIBRARIES[platform]
    if ctypes.util.find_library(lib) is None:
        raise OSError(f"{soname} not found")
    _select_pyopengl(platform)
    if platform == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    ctx = GLContext(width, height)
    ctx.make_current()
    return ctx


def gl_context(width: int, height: int) -> tuple[Any, str]:
    """An off-screen GL context, current, and the platform that gave it ("egl" | "osmesa").

    Tries ``MUJOCO_GL`` first (default egl), then the other one.
    """
    first = os.environ.get("MUJOCO_GL", "egl").lower()
    order = [first] + [p for p in GL_LIBRARIES if p != first]
    errors = []
    for platform in order:
        if platform not in GL_LIBRARIES:
            errors.append(f"MUJOCO_GL={platform}: not an off-screen platform (egl, osmesa)")
            continue
        try:
            return _make_context(platform, width, height), platform
        except Exception as exc:  # any failure of one platform means: try the next one
            errors.append(f"{platform}: {type(exc).__name__}: {exc}")
    pkgs = "; ".join(f"{p}: {GL_LIBRARIES[p][1]} (Debian: apt-get install {GL_LIBRARIES[p][2]})"
                     for p in GL_LIBRARIES)
    raise RenderError("no off-screen OpenGL context could be created (" + " | ".join(errors)
                      + f"); install one of: {pkgs}")


class OffscreenRenderer:
    """RGB frames of a model from a named camera, drawn off-screen (W x H px)."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, markers: bool = True):
        self.model, self.width, self.height = model, int(width), int(height)
        self.ctx, self.platform = gl_context(self.width, self.height)
        self.scene = mujoco.MjvScene(model, maxgeom=2000)
        self.con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.option = mujoco.MjvOption()
        self.option.geomgroup[MARKER_GROUP] = 1 if markers else 0
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.viewport = mujoco.MjrRect(0, 0, self.width, self.height)
        self.rgb = np.zeros((self.height, self.width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData, camera_id: int,
               insets: tuple[tuple[int, tuple[int, int, int, int]], ...] = ()) -> np.ndarray:
        """The frame of camera ``camera_id``, with each (camera id, (left, top, width,
        height) px) of ``insets`` drawn over it, without markers (so the tracker sees each
        marker once, in the calibrated view)."""
        self.camera.fixedcamid = camera_id
        mujoco.mjv_updateScene(self.model, data, self.option, None, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        mujoco.mjr_render(self.viewport, self.scene, self.con)
        if insets:
            marker_flag = self.option.geomgroup[MARKER_GROUP]
            self.option.geomgroup[MARKER_GROUP] = 0
            for cam_id, (left, top, w, h) in insets:
                self.camera.fixedcamid = cam_id
                mujoco.mjv_updateScene(self.model, data, self.option, None, self.camera,
                                       mujoco.mjtCatBit.mjCAT_ALL, self.scene)
                # OpenGL's viewport origin is the bottom-left corner
                mujoco.mjr_render(mujoco.MjrRect(left, self.height - top - h, w, h),
                                  self.scene, self.con)
            self.option.geomgroup[MARKER_GROUP] = marker_flag
        mujoco.mjr_readPixels(self.rgb, None, self.viewport, self.con)
        return np.flipud(self.rgb).copy()  # OpenGL's rows run bottom-up

    def close(self) -> None:
        self.con.free()
        self.ctx.free()


# ---------------------------------------------------------------------------------------------
# calibration and ground truth


def camera_calibration(model: mujoco.MjModel, data: mujoco.MjData, camera_id: int,
                       width: int, height: int):
    """The pinhole :class:`~pendulab.vision.calibration.CameraCalibration` of a camera that
    looks perpendicular at the rig plane (image x = world +x, image up = world +z), else None.
    """
    from pendulab.vision.calibration import CameraCalibration

    xmat = data.cam_xmat[camera_id].reshape(3, 3)
    right, up = xmat[:, 0], xmat[:, 1]
    if not (np.allclose(right, [1, 0, 0], atol=1e-9) and np.allclose(up, [0, 0, 1], atol=1e-9)):
        return None
    pos = data.cam_xpos[camera_id]
    if pos[1] >= 0:
        return None
    return CameraCalibration(int(width), int(height), float(model.cam_fovy[camera_id]),
                             float(-pos[1]), (float(pos[0]), float(-pos[2])))


def _overlay_insets(frame: np.ndarray, insets) -> np.ndarray:
    """A thin dark border and the caption of each close-up."""
    import cv2

    scale = max(0.35, frame.shape[0] / 1300)
    for inset in insets:
        left, top, w, h = inset.rect
        cv2.rectangle(frame, (left - 1, top - 1), (left + w, top + h), (40, 40, 40), 1)
        (tw, th), base = cv2.getTextSize(inset.label, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
        cv2.rectangle(frame, (left, top), (left + tw + 8, top + th + base + 6), (40, 40, 40),
                      -1)
        cv2.putText(frame, inset.label, (left + 4, top + th + 3), cv2.FONT_HERSHEY_SIMPLEX,
                    scale, (255, 255, 255), 1, cv2.LINE_AA)
    return frame


def _overlay_time(frame: np.ndarray, t: float) -> np.ndarray:
    import cv2

    text = f"t = {t:.3f} s"
    scale = max(0.4, frame.shape[0] / 960)
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    x, y = 8, frame.shape[0] - 8
    # white on a dark grey box: readable on any background and far from every marker hue
    cv2.rectangle(frame, (x - 4, y - h - 6), (x + w + 4, y + base), (40, 40, 40), -1)
    cv2.putText(frame, text, (x, y - 2), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1,
                cv2.LINE_AA)
    return frame


def _write_truth(path: Path, rows: list[list[float]], names: list[str]) -> None:
    header = ["frame", "time"]
    for n in names:
        x, y = {"slider": ("x_slider", "y_slider"), "m1": ("x1", "y1"),
                "m2": ("x2", "y2")}[n]
        header += [x, y, f"u_{n}", f"v_{n}"]
    lines = ["# true marker centres: model frame (m, Y down) and pixels (u right, v down, "
             "pixel-centre coordinates) of the camera in the calibration", ",".join(header)]
    lines += [",".join(f"{int(r[0])}" if i == 0 else f"{v:.10g}" for i, v in enumerate(r))
              for r in rows]
    write_text_atomic(path, "\n".join(lines) + "\n")


# ---------------------------------------------------------------------------------------------
# the video


def render_video(scenario: Scenario | str, path: str | Path, fps: float = 30.0,
                 size: tuple[int, int] = (640, 480), seconds: float | None = None,
                 camera: str | None = None, markers: bool = True) -> dict[str, Any]:
    """Simulate ``scenario`` on MuJoCo and write an H.264 mp4 of it.

    Frames at t0 + k / fps (s), k = 0 .. round(seconds * fps) - 1; ``seconds`` defaults to the
    scenario's duration. ``camera`` is a camera of ``rig.xml`` (default ``front``). With
    ``markers`` the coloured markers are drawn and, for a camera perpendicular to the rig
    plane, the calibration and the true marker pixels are written next to the video.
    Returns a summary: paths, frames, fps, size, status, wall times (s), GL platform.
    """
    import imageio.v2 as imageio

    from pendulab import load_scenario
    from pendulab.backend import resolve_options
    from pendulab.progress import bar

    from .backend import OPTIONS, prepare, read_world
    from .rig import run_extent, video_layout

    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    width, height = (int(v) for v in size)
    if width < 16 or height < 16 or width % 2 or height % 2:
        raise RenderError(f"--size {width}x{height}: width and height must be even and >= 16 px"
                          " (H.264 with 4:2:0 chroma)")
    if not (math.isfinite(fps) and fps > 0):
        raise RenderError(f"--fps {fps!r}: must be a positive number of frames per second")
    span = sc.simulation.t_end - sc.simulation.t_start if seconds is None else float(seconds)
    if not (math.isfinite(span) and span > 0):
        raise RenderError(f"--seconds {seconds!r}: must be > 0")
    n_frames = max(1, int(round(span * fps)))
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise RenderError(f"output {str(path)!r}: expected a .mp4 file")
    opts = resolve_options(sc, "mujoco", OPTIONS)
    t0 = sc.simulation.t_start
    run = prepare(sc, opts, t0=t0, offscreen=(width, height), aspect=width / height)
    m, d = run.model, run.data
    cam_name = camera or "front"
    cam_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, cam_name)
    if cam_id < 0:
        names = [m.camera(i).name for i in range(m.ncam)]
        raise RenderError(f"--camera {cam_name!r}: unknown camera (rig.xml has: "
                          f"{', '.join(names)})")
    insets = (video_layout(sc, (width, height), run_extent(sc)).insets
              if cam_name == "front" else ())
    inset_cams = tuple((m.camera(i.camera).id, i.rect) for i in insets)
    start = _time.perf_counter()
    renderer = OffscreenRenderer(m, width, height, markers)
    roles = [r for r in MARKER_BODIES if r != "m2" or sc.rig.connection != "none"]
    truth_rows: list[list[float]] = []
    status = "completed"
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(run.callback)
    t_sim = t_render = 0.0
    written = 0
    try:
        with atomic_path(path, suffix=".mp4") as tmp:
            mujoco.mj_forward(m, d)
            calib = camera_calibration(m, d, cam_id, width, height) if markers else None
            writer = imageio.get_writer(str(tmp), format="FFMPEG", fps=fps, codec="libx264",
                                        pixelformat="yuv420p", macro_block_size=1, quality=8)
            try:
                with bar(n_frames, "render", "frame") as pb:
                    for k in range(n_frames):
                        t = t0 + k / fps
                        a = _time.perf_counter()
                        if k:
                            run.advance(t)
                        if run.diverged():
                            status = "diverged"
                            break
                        b = _time.perf_counter()
                        frame = renderer.render(d, cam_id, inset_cams)
                        frame = _overlay_time(_overlay_insets(frame, insets), t)
                        writer.append_data(frame)
                        written += 1
                        t_render += _time.perf_counter() - b
                        t_sim += b - a
                        if calib is not None:
                            s = read_world(run)
                            pts = {"slider": (s["X0"], 0.0), "m1": (s["x1"], s["y1"]),
                                   "m2": (s["x2"], s["y2"])}
                            row: list[float] = [k, t]
                            for r in roles:
                                u, v = calib.project(np.asarray(pts[r]))
                                row += [pts[r][0], pts[r][1], float(u), float(v)]
                            truth_rows.append(row)
                        pb.update(1)
            finally:
                writer.close()
            out: dict[str, Any] = {"video": path}
            if calib is not None:
                from pendulab.vision.calibration import write_calibration

                cal_path = path.with_suffix(".calibration.toml")
                truth_path = path.with_suffix(".truth.csv")
                write_calibration(calib, cal_path)
                _write_truth(truth_path, truth_rows, roles)
                out.update(calibration=cal_path, truth=truth_path)
    finally:
        mujoco.set_mjcb_control(previous)
        renderer.close()
    out.update(frames=written, n_frames=n_frames,
               fps=fps, size=(width, height), status=status, camera=cam_name,
               platform=renderer.platform, wall_time=_time.perf_counter() - start,
               simulate_time=t_sim, render_time=t_render)
    return out


#: the rig's parts whose image a video must hold: geoms of rig.xml by the part they draw
RIG_PARTS = {
    "M": ("M_bob", "M_plunger"), "m1": ("m1_bob",), "m2": ("m2_bob",),
    "slider": ("slider_carriage",), "pulley_O1": ("pulley_O1",), "pulley_O2": ("pulley_O2",),
    "coil_upper": ("coil_upper",), "coil_lower": ("coil_lower",),
}


def body_pixel_extents(scenario: Scenario | str, size: tuple[int, int] = (640, 480),
                       times=None) -> dict[str, tuple[float, float, float, float]]:
    """Where each part of the rig (:data:`RIG_PARTS`) lies in the image of the camera
    ``front`` over a run: (u_min, u_max, v_min, v_max) in px (u right, v down), the union over
    the sample times ``times`` (s; default the scenario's output times) of each geom's
    bounding circle (centre +- its bounding radius) projected with the camera's calibration.

    The run is the one a video steps (the model built for ``size``, pendulab's forces on).
    """
    from pendulab import load_scenario
    from pendulab.backend import output_times, resolve_options

    from .backend import OPTIONS, prepare

    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    width, height = (int(v) for v in size)
    run = prepare(sc, resolve_options(sc, "mujoco", OPTIONS), t0=sc.simulation.t_start,
                  offscreen=(width, height), aspect=width / height)
    m, d = run.model, run.data
    mujoco.mj_forward(m, d)
    calib = camera_calibration(m, d, m.camera("front").id, width, height)
    mpp = float(calib.metres_per_pixel)
    geoms = {part: [m.geom(g).id for g in names
                    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) >= 0]
             for part, names in RIG_PARTS.items()}
    geoms = {k: v for k, v in geoms.items() if v}  # m2 is absent without a link
    ext = {k: [math.inf, -math.inf, math.inf, -math.inf] for k in geoms}
    ts = output_times(sc) if times is None else np.asarray(times, dtype=float)
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(run.callback)
    try:
        for t in ts:
            run.advance(float(t))
            if run.diverged():
                raise RenderError(f"the run diverged at t = {t:.4g} s")
            for part, ids in geoms.items():
                for g in ids:
                    x, _, z = d.geom_xpos[g]
                    u, v = calib.project(np.array([x, -z]))
                    r = float(m.geom_rbound[g]) / mpp
                    e = ext[part]
                    e[:] = [min(e[0], u - r), max(e[1], u + r), min(e[2], v - r),
                            max(e[3], v + r)]
    finally:
        mujoco.set_mjcb_control(previous)
    return {k: (float(a), float(b), float(c), float(e)) for k, (a, b, c, e) in ext.items()}


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480); RenderError otherwise."""
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise RenderError(f"--size {text!r}: expected WIDTHxHEIGHT in px, e.g. 640x480") from None
    return w, h


def render_cli(args) -> int:
    """``pendulab render``: args has scenario, set, backend, output, fps, size, seconds,
    camera, markers."""
    from pendulab.scenario import load_scenario, parse_overrides

    if getattr(args, "backend", "reference") not in ("reference", "mujoco", None):
        raise RenderError(f"--backend {args.backend!r}: videos are rendered on the MuJoCo rig "
                          "(leave --backend out or pass mujoco)")
    sc = load_scenario(args.scenario, parse_overrides(args.set))
    out = render_video(sc, args.output, fps=float(args.fps), size=parse_size(args.size),
                       seconds=args.seconds, camera=args.camera, markers=bool(args.markers))
    print(f"wrote: {out['video']}")
    for key in ("calibration", "truth"):
        if key in out:
            print(f"wrote: {out[key]}")
    if out["status"] != "completed":
        print(f"warning: the run ended early ({out['status']})", file=sys.stderr)
    return 0
