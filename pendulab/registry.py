"""The backend registry, found through the entry-point group ``pendulab.backends``.

A third party adds an engine by declaring an entry point in its own distribution; nothing in
this repository changes. The reference backend registers itself the same way. (Friction laws
and actuators are compiled into the kernel and have no plugin group: README, "Where a change
goes".)

Entry points are read afresh whenever ``sys.path`` has changed since the last read, so a
distribution that becomes importable during a session (a plugin directory put on the path)
is seen without a restart.
"""

from __future__ import annotations

import sys
from functools import cache
from importlib.metadata import EntryPoint, entry_points

from pendulab.errors import ScenarioError, did_you_mean

BACKEND_GROUP = "pendulab.backends"
#: the bundled backends first, in this order; others after them by name
BUNDLED_ORDER = ("reference", "mujoco", "exudyn", "pymunk")


@cache
def _entry_points_on(group: str, path: tuple[str, ...]) -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=group)}


def _entry_points(group: str) -> dict[str, EntryPoint]:
    return _entry_points_on(group, tuple(sys.path))


def backend_names() -> list[str]:
    names = list(_entry_points(BACKEND_GROUP))
    return sorted(names, key=lambda n: (BUNDLED_ORDER.index(n) if n in BUNDLED_ORDER
                                        else len(BUNDLED_ORDER), n))


@cache
def _instance(ep: EntryPoint):
    return ep.load()()


def get_backend(name: str):
    """An instance of the named backend (raises ScenarioError for an unknown name)."""
    eps = _entry_points(BACKEND_GROUP)
    if name not in eps:
        raise ScenarioError(f"backend '{name}': unknown (registered: {', '.join(backend_names())})"
                            + did_you_mean(name, backend_names()))
    return _instance(eps[name])
