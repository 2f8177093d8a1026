"""The backend registry, found through the entry-point group ``pendulab.backends``.

A third party adds an engine by declaring an entry point in its own distribution; nothing in
this repository changes. The reference backend registers itself the same way. (Friction laws
and actuators are compiled into the kernel and have no plugin group: README, "Where a change
goes".)
"""

from __future__ import annotations

from functools import cache
from importlib.metadata import entry_points

from pendulab.scenario import ScenarioError

BACKEND_GROUP = "pendulab.backends"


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
