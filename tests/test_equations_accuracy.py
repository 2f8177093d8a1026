"""Issue 17, point 5: the simplified generated equations keep the reference runs' global error.

The new arithmetic changes the last bits of every right-hand side, so the step sequences
differ from those of the former (unsimplified) equations, and with them the global error of a
run at rtol = atol = 1.5e-6: between runs whose tolerances differ by 0.1 %, the maximum error
against an rtol = 1e-13 reference varies by a factor of 5 (the tanh friction law switches
within eps = 1e-4 m/s, and where the steps fall around a switch decides the error). One run
is one draw; the yardstick is the geometric mean over ``N_TOLERANCES`` tolerances 1.5e-6 (1 +
j 1e-3), which the former equations gave as ``FORMER_GMEAN`` (commit 3fc39d4, the last with
the unsimplified equations; the command at the constant). Its standard error is about 8 %
(log standard deviation ~0.45 over 32 draws), so "no worse" is asserted as at most 1.25 times
the former value (3 standard errors) -- a real loss of accuracy would be a factor, as would be
a wrong equation (tests/test_equations_simplified.py checks them to rounding).
"""

from __future__ import annotations

import numpy as np
import pytest

import pendulab

N_TOLERANCES = 32
TOLERANCES = 1.5e-6 * (1.0 + 1e-3 * np.arange(N_TOLERANCES))
COORDINATES = ("l1", "l2", "phi1", "phi2")

CASES = {
    # a Fig. 9 orbit from the Fig. 8 start (it settles on the period-1 orbit), and the Fig. 8
    # transient while it is not yet chaotic (after ~15 s the 1e-13 runs themselves part)
    "fig09_omega_8.1_60s": ("fig09_bifurcation", {"excitation.omega": 8.1,
                                                  "simulation.t_end": 60.0}),
    "fig08_10s": ("fig08_friction", {"simulation.t_end": 10.0}),
}

# geometric mean of the max |error| (m and rad, the largest of the four coordinates) with the
# equations of commit 3fc39d4, measured by this file's own function there:
#   git worktree add --detach ../base 3fc39d4 && cp tests/test_equations_accuracy.py ../base/tests/
#   cd ../base && .venv/bin/python -m pytest -q -s tests/test_equations_accuracy.py
# (the printed "gmean" lines are these numbers; "this tree": the same with the simplified ones)
FORMER_GMEAN = {
    "fig09_omega_8.1_60s": 3.0730e-03,  # this tree: 3.0799e-03
    "fig08_10s": 3.6994e-03,  # this tree: 3.8340e-03
}


def global_errors(name: str, overrides: dict) -> np.ndarray:
    """Max over samples and coordinates of |y - y_ref| for each of ``TOLERANCES``; y_ref the
    compiled DOP853 at rtol = atol = 1e-13 (converged to 1e-7 there: 1e-12 against 1e-13)."""
    ref = pendulab.simulate(pendulab.load_scenario(name, overrides={
        **overrides, "simulation.integrator": "dop853", "simulation.rtol": 1e-13,
        "simulation.atol": 1e-13}))
    sc = pendulab.load_scenario(name, overrides=overrides)
    errors = []
    for tol in TOLERANCES:
        run = pendulab.simulate(sc.replace(**{"simulation.rtol": float(tol),
                                              "simulation.atol": float(tol)}))
        assert run.attrs["status"] == "completed"
        errors.append(max(float(np.max(np.abs(run[c].values - ref[c].values)))
                          for c in COORDINATES))
    return np.array(errors)


@pytest.mark.parametrize("case", list(CASES))
def test_global_error_no_worse_than_the_former_equations(case):
    name, overrides = CASES[case]
    errors = global_errors(name, overrides)
    gmean = float(np.exp(np.mean(np.log(errors))))
    print(f"{case}: gmean {gmean:.4e} (min {errors.min():.3e}, max {errors.max():.3e}, "
          f"log sd {np.std(np.log(errors)):.2f})")
    assert gmean <= 1.25 * FORMER_GMEAN[case], (gmean, FORMER_GMEAN[case])
