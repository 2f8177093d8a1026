"""The generated (simplified) equations equal the unsimplified Lagrange derivation to rounding.

``models/derivation.py`` tidies each mechanical right-hand side (sin^2 + cos^2 = 1, the
difference angle, the sums m1 + m2 and l20 + l2) and puts the friction coupling over one
denominator before the code is generated; ``derive(..., simplified=False)`` gives A and b
straight from the Lagrange equations, lambdified here as the yardstick. The generated
functions run as plain Python (``py_func``): the same expressions, no compile in the test.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from pendulab.models import derivation
from pendulab.models.generated import equations

RTOL = 1e-12  # of each entry, plus RTOL times the largest entry of its output array

STATE_RANGES = {  # m, rad, m/s, rad/s
    "l1": (0.05, 3.0), "l2": (-0.3, 0.5), "phi1": (-1.5, 1.5), "phi2": (-3.0, 3.0),
    "l1_dot": (-3.0, 3.0), "l2_dot": (-3.0, 3.0), "phi1_dot": (-10.0, 10.0),
    "phi2_dot": (-15.0, 15.0),
}
INPUT_RANGES = {  # m/s, m/s^2, N, friction coefficients (|kappa| < 2: the law's pole)
    "X0_dot": (-2.0, 2.0), "X0_ddot": (-30.0, 30.0), "F_em": (-20.0, 20.0),
    "f1": (-0.5, 0.5), "f2": (-0.5, 0.5),
}
PARAM_RANGES = {  # kg, m, N/m, N s/m, m/s^2, m, m, N s/m
    "M": (0.1, 5.0), "m1": (0.1, 3.0), "m2": (0.1, 3.0), "l20": (0.3, 2.0), "k": (1.0, 300.0),
    "c": (0.0, 3.0), "g": (9.0, 10.0), "s": (0.5, 2.0), "Ln": (2.0, 15.0), "d1": (0.0, 3.0),
    "d2": (0.0, 3.0),
}
RANGES = {**STATE_RANGES, **INPUT_RANGES, **PARAM_RANGES}


@pytest.fixture(scope="module")
def unsimplified():
    """Per connection: its argument names and the lambdified raw (A, b) and, for the spring
    link, the raw derivatives that ``jac_spring`` returns."""
    _, _, _, _, _, inp = derivation._symbols()
    out = {}
    for conn in derivation.CONNECTIONS:
        names, A, b, _ = derivation.derive(conn, simplified=False)
        args = list(inspect.signature(getattr(equations, f"eom_{conn}").py_func).parameters)
        syms = [sp.Symbol(a, real=True) for a in args]
        entry = {"args": args, "eom": sp.lambdify(syms, (A.tolist(), list(b)), modules="math")}
        if conn == "spring":
            state = derivation._state_symbols(names)
            n = len(names)
            dA = [[[sp.diff(A[i, j], y) for y in state] for j in range(n)] for i in range(n)]
            dA_df = [[[sp.diff(A[i, j], f) for f in (inp["f1"], inp["f2"])] for j in range(n)]
                     for i in range(n)]
            jac = (dA, b.jacobian(state).tolist(), dA_df,
                   b.jacobian([inp["f1"], inp["f2"]]).tolist(), list(b.diff(inp["F_em"])))
            entry["jac"] = sp.lambdify(syms, jac, modules="math")
        out[conn] = entry
    return out


def _point(draw, args):
    values = {a: draw(st.floats(*RANGES[a], allow_nan=False)) for a in args if a in RANGES}
    # the switches: dynamic / quasi-static normal tension, per-pulley / paper cable speed
    values["nd"] = float(draw(st.sampled_from([0, 1])))
    values["cs"] = float(draw(st.sampled_from([0, 1])))
    return values


def _assert_close(generated, raw, what):
    generated = np.asarray(generated, dtype=float)
    raw = np.asarray(raw, dtype=float).reshape(generated.shape)
    tol = RTOL * (np.abs(raw) + np.max(np.abs(raw)) + 1e-300)
    bad = np.abs(generated - raw) > tol
    assert not bad.any(), (what, np.argwhere(bad)[:3], generated[bad][:3], raw[bad][:3])


@pytest.mark.parametrize("conn", list(derivation.CONNECTIONS))
@given(data=st.data())
def test_generated_equations_equal_the_unsimplified_derivation(unsimplified, conn, data):
    entry = unsimplified[conn]
    v = _point(data.draw, entry["args"])
    call = [v[a] for a in entry["args"]]
    A_raw, b_raw = (np.array(x, dtype=float) for x in entry["eom"](*call))
    A, b = getattr(equations, f"eom_{conn}").py_func(*call)
    _assert_close(A, A_raw, f"A of {conn}")
    _assert_close(b, b_raw, f"b of {conn}")
    n = len(b)
    scalars = getattr(equations, f"eom_{conn}_scalars").py_func(*call)
    upper = [A_raw[i, j] for i in range(n) for j in range(i, n)]
    _assert_close(scalars, upper + list(np.ravel(b_raw)), f"eom_{conn}_scalars")


@given(data=st.data())
def test_spring_jacobians_equal_the_unsimplified_derivatives(unsimplified, data):
    entry = unsimplified["spring"]
    v = _point(data.draw, entry["args"])
    call = [v[a] for a in entry["args"]]
    raw = entry["jac"](*call)
    gen = equations.jac_spring.py_func(*call)
    for name, g, r in zip(("dA_dy", "db_dy", "dA_df", "db_df", "db_dF"), gen, raw):
        _assert_close(g, r, name)
    # the tangent equations' column sums: c[i, m] = db_i/dy_m - sum_j dA_ij/dy_m q''_j, plus
    # the friction slopes' terms in the l1' column and the solenoid's in the l1 column
    qdd = np.array([data.draw(st.floats(-50.0, 50.0)) for _ in range(4)])
    df1, df2, dF_dyM = (data.draw(st.floats(-1e4, 1e4)) for _ in range(3))
    dA, db, dA_df, db_df, db_dF = (np.asarray(r, dtype=float) for r in raw)
    db = db.reshape(4, 8)
    db_df = db_df.reshape(4, 2)
    db_dF = db_dF.reshape(4)
    c = db - np.einsum("ijm,j->im", dA, qdd)
    c[:, 4] += db_df @ [df1, df2] - np.einsum("ijf,f,j->i", dA_df, [df1, df2], qdd)
    c[:, 0] -= db_dF * dF_dyM
    cols = equations.jac_spring_columns.py_func(*call, *qdd, df1, df2, dF_dyM)
    # returned column by column (m outer, i inner)
    _assert_close(cols, c.T.ravel(), "jac_spring_columns")
