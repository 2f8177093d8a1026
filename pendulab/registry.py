"""Plugin registries found through entry points (``pendulab.backends``, ``pendulab.actuators``).

A third party adds an engine by declaring an entry point in its own distribution; nothing in
this repository changes. The reference backend registers itself the same way.
"""

from __future__ import annotations

from functools import cache
from importlib.metadata import entry_points

from pendulab.scenario import ScenarioError

BACKEND_GROUP = "pendulab.backends"
ACTUATOR_GROUP = "pendulab.actuators"


@cache
def _entry_points(group: str) -> dict:
    return {ep.name: ep for ep in entry_points(group=group)}


def backend_names() -> list[str]:
    order = ["reference", "mujoco", "exudyn", "pymunk"]
    names = list(_entry_points(BACKEND_GROUP))
    return sorted(names, key=lambda n: (order.index(n) if n in order else len(order), n))


@cache
def get_backend(name: str):
    """An instance of the named backend (raises ScenarioError for an unknown name)."""
    eps = _entry_points(BACKEND_GROUP)
    if name not in eps:
        raise ScenarioError(f"backend '{name}': unknown (registered: {', '.join(backend_names())})")
    return eps[name].load()()


def actuator_names() -> list[str]:
    return sorted(_entry_points(ACTUATOR_GROUP))


def get_actuator(name: str):
    eps = _entry_points(ACTUATOR_GROUP)
    if name not in eps:
        raise ScenarioError(f"actuator '{name}': unknown (registered: {', '.join(eps)})")
    return eps[name].load()
