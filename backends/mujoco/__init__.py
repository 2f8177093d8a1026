"""MuJoCo backend: ``rig.xml`` (the MJCF template), ``rig`` (MjSpec builder and MJCF export),
``backend`` (the Backend), ``render`` (off-screen video), ``convergence`` (timestep study)."""

from .log import route_warnings

# before any model runs: keep MuJoCo from writing MUJOCO_LOG.TXT into the working directory
route_warnings()

from .backend import ACCURATE_OPTIONS, OPTIONS, MujocoBackend  # noqa: E402

__all__ = ["ACCURATE_OPTIONS", "OPTIONS", "MujocoBackend"]
