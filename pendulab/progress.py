"""Progress bars (tqdm) for long work, switched off globally by ``--no-progress``."""

from __future__ import annotations

import os

from tqdm.auto import tqdm

_ENABLED = [os.environ.get("PENDULAB_PROGRESS", "1") != "0"]

# n and total are simulated seconds (floats summed from chunk lengths) or counts: shown with
# 4 significant digits, so 0.46 + 2.3 reads 2.76, not 2.7600000000000002
BAR_FORMAT = ("{l_bar}{bar}| {n:.4g}/{total:.4g} {unit} "
              "[{elapsed}<{remaining}, {rate_fmt}{postfix}]")


def set_enabled(flag: bool) -> None:
    _ENABLED[0] = bool(flag)
    # worker processes (Dask, process pools) start later and read the environment, not this flag
    os.environ["PENDULAB_PROGRESS"] = "1" if flag else "0"


def enabled() -> bool:
    return _ENABLED[0]


def bar(total: float, desc: str, unit: str = "s", **kw) -> tqdm:
    """A tqdm bar over ``total`` (in ``unit``) that is silent when progress is disabled."""
    kw.setdefault("bar_format", BAR_FORMAT)
    return tqdm(total=total, desc=desc, unit=unit, disable=not enabled(), leave=False,
                dynamic_ncols=True, **kw)
