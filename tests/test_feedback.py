"""What a user is told: the cold-cache notice, wall_time without compilation, progress totals,
the warning on unconverged exponents."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from pendulab import progress
from pendulab.scenario import load_scenario

_COLD_PROBE = """
from pendulab.integrator import compile_notice
from pendulab.integrator.dopri import _integrate_impl
print(compile_notice.cache_is_cold(_integrate_impl))
print(compile_notice.announce_compile(_integrate_impl))
print(compile_notice.announce_compile(_integrate_impl))
"""


def test_an_empty_cache_gets_one_notice_on_stderr(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    done = subprocess.run([sys.executable, "-c", _COLD_PROBE], env=env, capture_output=True,
                          text=True, check=True)
    assert done.stdout.split() == ["True", "True", "False"]  # cold; told once per process
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "compiling the numerical kernels" in lines[0]


def test_a_filled_cache_is_not_cold():
    from pendulab.integrator import compile_notice, dopri

    dopri.kernel()  # loads (or, on a cold cache, compiles and saves) the kernel
    assert not compile_notice.cache_is_cold(dopri._integrate_impl)


def test_wall_time_excludes_the_first_calls_compilation(monkeypatch):
    """The first integration of a process pays compiling; the backend spends it on a run that
    ends at the start time, outside the timer, and stores it as compile_time."""
    from pendulab.backends.reference import backend as ref

    real = ref.integrate_chunked
    calls: list[int] = []
    compile_s = 0.5

    def compiling_first(scenario, t, y0, **opts):
        calls.append(t.size)
        if len(calls) == 1:
            time.sleep(compile_s)  # what numba spends on a cold cache
        return real(scenario, t, y0, **opts)

    monkeypatch.setattr(ref, "integrate_chunked", compiling_first)
    traj = ref.ReferenceBackend().simulate(load_scenario("conservative:quick"))
    assert calls[0] == 1 and calls[1] > 1
    assert traj.attrs["compile_time"] >= compile_s
    assert traj.attrs["wall_time"] < compile_s
    assert traj.attrs["status"] == "completed"


def test_progress_totals_are_rounded(monkeypatch):
    monkeypatch.setattr(progress, "_ENABLED", [True])
    out = io.StringIO()
    with progress.bar(5.0, "reference", file=out) as pb:
        for _ in range(3):
            pb.update(0.92)  # tqdm sums the chunks: 2.7600000000000002
        text = str(pb)
    assert pb.n == 2.7600000000000002
    assert "2.76/5 s" in text and "2.7600000000000002" not in text


def test_unconverged_exponents_are_those_whose_error_exceeds_them():
    from pendulab.analysis.cli import unconverged_exponents

    lam = np.array([0.027, -0.5, 0.0004, -2.0])
    err = np.array([0.108, 0.01, 0.001, 2.5])
    np.testing.assert_array_equal(unconverged_exponents(lam, err), [0, 2, 3])
    assert unconverged_exponents(lam[1:2], err[1:2]).size == 0


@pytest.mark.timeout(600)
def test_short_lyapunov_run_warns_and_flags(tmp_path, capsys):
    import xarray as xr

    from pendulab.cli import main

    out = tmp_path / "ly"
    assert main(["--no-progress", "lyapunov", "fig11_poincare_chaotic:quick", "--set",
                 "sweep.periods=12", "--set", "sweep.record_from=10", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    with xr.open_dataset(out / "lyapunov.nc") as ds:
        lam, sigma = ds["exponents"].values, ds["error"].values
        flag = ds.attrs["unconverged_exponents"]
    unsettled = [str(i + 1) for i in np.flatnonzero(sigma > np.abs(lam))]
    assert unsettled, "two recorded periods should leave some exponent unsettled"
    assert flag == ",".join(unsettled)
    assert "warning: " in err and f"lambda_{unsettled[0]}" in err


@pytest.mark.parametrize("module", ["pendulab", "pendulab.analysis.periods",
                                    "pendulab.analysis.system"])
def test_imports_leave_xarray_and_the_kernels_unloaded(module):
    """Importing stays under a second: xarray (with pandas, seconds) and the compiled kernels
    load where a run needs them."""
    probe = (f"import sys, {module}; "
             "print(sorted(m for m in ('xarray', 'pandas', 'pendulab.models.kernel') "
             "if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          check=True)
    assert done.stdout.strip() == "[]"
