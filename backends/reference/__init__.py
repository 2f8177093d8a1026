"""The reference backend (compiled ODE integrator); registered as entry point 'reference'."""

from .backend import ReferenceBackend

__all__ = ["ReferenceBackend"]
