"""Whether numba's cache holds the compiled kernel; the one-line notice when it does not.

The integrator kernel (:func:`pendulab.integrator.dopri.kernel`) is the largest compiled function
and every run loads it first; its cache index (a ``.nbi`` file next to the module, or under
``NUMBA_CACHE_DIR``) exists once it has been compiled for the current source. Reading that index
is one small pickle: cheap enough to ask on every first kernel load of a process.
"""

from __future__ import annotations

import sys
from typing import Any

RUN_COMPILE_SECONDS = 15
"""About how long (s, CPU) a cold compile of what one reference run needs takes (2-core machine,
``benchmarks/cold_start.py``)."""
WARMUP_SECONDS = 70
"""About how long (s, CPU) ``python -m pendulab.warmup`` takes on an empty cache."""

_ANNOUNCED = [False]


def cache_is_cold(py_func: Any) -> bool:
    """True when numba's cache holds no compiled version of ``py_func`` for its current source.

    A missing index, or one written for another version of the source file, counts as cold.
    Reading the cache uses numba's cache classes; should their internals change, the answer is
    False (no notice) rather than an error.
    """
    try:
        from numba.core.caching import FunctionCache

        return not FunctionCache(py_func)._cache_file._load_index()
    except Exception:
        return False


def suppress() -> None:
    """No notice in this process (a caller that says so itself, as the warm-up does)."""
    _ANNOUNCED[0] = True


def announce_compile(py_func: Any) -> bool:
    """Print one line on stderr (once per process) when ``py_func`` must be compiled from
    scratch; returns whether it did."""
    if _ANNOUNCED[0] or not cache_is_cold(py_func):
        return False
    _ANNOUNCED[0] = True
    print(f"pendulab: compiling the numerical kernels (no numba cache yet; once, about "
          f"{RUN_COMPILE_SECONDS} s; `make install` or `python -m pendulab.warmup` does it ahead)",
          file=sys.stderr, flush=True)
    return True
