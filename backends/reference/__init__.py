"""The reference backend (compiled ODE integrator); registered as entry point 'reference'."""

from .backend import ReferenceBackend, integrate_scenario

__all__ = ["ReferenceBackend", "integrate_scenario"]
