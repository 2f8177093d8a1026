"""Progress bars (tqdm) for long work, switched off globally by ``--no-progress``."""

from __future__ import annotations

import os

from tqdm.auto import tqdm

_ENABLED = [os.environ.get("PENDULAB_PROGRESS", "1") != "0"]


def set_enabled(flag: bool) -> None:
    _ENABLED[0] = bool(flag)


def enabled() -> bool:
    return _ENABLED[0]


def bar(total: float, desc: str, unit: str = "s", **kw) -> tqdm:
    """A tqdm bar that is silent when progress is disabled."""
    return tqdm(total=total, desc=desc, unit=unit, disable=not enabled(), leave=False,
                dynamic_ncols=True, **kw)
