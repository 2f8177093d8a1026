"""The install's warm-up (``python -m pendulab.warmup``) compiles what every bundled scenario's
run uses, so that after it no run compiles anything.

A run compiles the kernel variants ``kernel.reference_functions`` hands it and the integrator
kernel of its method (``integrator.dopri.kernel``). The fast test records what the warm-up's
own runs are handed and checks every bundled scenario against it; the slow one runs the
warm-up on an empty cache in a fresh process and then each bundled scenario, counting numba's
compilations.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from pendulab import warmup
from pendulab.integrator import dopri
from pendulab.models import kernel as K
from pendulab.models.parameters import pack
from pendulab.scenario import list_scenarios, load_scenario


def _compiled_methods(names: list[str]) -> set[int]:
    return {dopri.METHODS[load_scenario(n).simulation.integrator] for n in names
            if not load_scenario(n).simulation.integrator.startswith("scipy")}


def test_every_bundled_scenario_runs_on_what_the_warmup_compiles(monkeypatch):
    handed: set = set()
    kernels: set[int] = set()
    real_functions, real_kernel = K.reference_functions, dopri.kernel

    def recording_functions(p):
        functions = real_functions(p)
        handed.update(functions)
        return functions

    def recording_kernel(method_code=dopri.DOPRI5):
        kernels.add(method_code)
        return real_kernel(method_code)

    monkeypatch.setattr(K, "reference_functions", recording_functions)
    monkeypatch.setattr(dopri, "kernel", recording_kernel)
    warmup.compile_kernels()  # loads from the cache the install filled
    names = list_scenarios()
    for name in names:
        functions = real_functions(pack(load_scenario(name)).p)
        assert set(functions) <= handed, (name, [f.py_func.__name__ for f in functions])
    assert _compiled_methods(names) <= kernels


_RUN_EVERY_SCENARIO = """
import sys
from numba.core import event
import pendulab
from pendulab.scenario import list_scenarios, load_scenario

compiled = []

class Count(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)

    def on_end(self, ev):
        pass

with event.install_listener("numba:compile", Count()):
    for name in list_scenarios():
        sc = load_scenario(name, {"simulation.t_end": 0.05, "simulation.dt_output": 0.01})
        pendulab.simulate(sc)
print(len(compiled), sorted(set(compiled)))
"""


@pytest.mark.slow
def test_after_the_warmup_on_an_empty_cache_no_bundled_scenario_compiles(tmp_path):
    """~80 s CPU: the warm-up from scratch, then a short run of every bundled scenario."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), PENDULAB_PROGRESS="0")
    subprocess.run([sys.executable, "-m", "pendulab.warmup"], env=env, check=True,
                   capture_output=True, timeout=900)
    done = subprocess.run([sys.executable, "-c", _RUN_EVERY_SCENARIO], env=env, check=True,
                          capture_output=True, text=True, timeout=900)
    count, names = done.stdout.strip().splitlines()[-1].split(" ", 1)
    assert int(count) == 0, names
