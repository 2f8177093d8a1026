"""MuJoCo backend: ``rig.xml`` (the MJCF template), ``rig`` (MjSpec builder and MJCF export),
``backend`` (the Backend), ``render`` (off-screen video), ``convergence`` (timestep study)."""

from .backend import ACCURATE_OPTIONS, OPTIONS, MujocoBackend

__all__ = ["ACCURATE_OPTIONS", "OPTIONS", "MujocoBackend"]
