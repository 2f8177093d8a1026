"""Symbolic derivation of the rig's equations of motion (sympy), written out as generated code.

From the energies of ``docs/physics.md`` (Y axis down, gravity +g along Y):

    T = 1/2 M (X0' + l1')^2 + 1/2 m1 |r1'|^2 + 1/2 m2 |r2'|^2
    U = M g (X0 - Ln + l1 + s) - m1 g l1 cos phi1 - m2 g (l1 cos phi1 + L2 cos phi2) + 1/2 k l2^2
    R = 1/2 c l2'^2                    (Kelvin-Voigt link: spring and dashpot in parallel)

with r1 = (X0 + l1 sin phi1, l1 cos phi1), r2 = r1 + L2 (sin phi2, cos phi2), L2 = l20 + l2,
the Lagrange equations give ``A(q) q'' = b(q, q', X0', X0'') + Q``. The generalized force on l1
is Q_l1 = F_em - T_R with the pulley friction tension jump T_R = (P - 1) T0 + Q_f, where the
capstan-like law of each pulley (docs/physics.md, corrected sign of the paper's eq. 15) gives

    T_i = [(2 + kappa_i) T_{i-1} + 2 d_i v_i] / (2 - kappa_i),  kappa_i = f_i sqrt(2 (1 - cos a_i))

with ``f_i`` the signed friction coefficient (mu_i tanh(v_i / eps) for the regularized law,
+-mu_i in a slip phase of the exact stick-slip model, the LuGre bristle output otherwise), wrap
angles a_1 = pi/2 and a_2 = pi/2 - phi1, cable speeds v_1 = cs X0' + l1' (cs = 1: per pulley,
cs = 0: the paper's l1' at both) and v_2 = l1'. The normal tension is
T0 = M g - F_em + nd M (X0'' + l1'') (nd = 1: "dynamic", from M's own equation; nd = 0:
"quasi_static"). T0 contains l1'', so friction is an algebraic loop, but linear in l1'' for given
f_i: it closes exactly by moving nd (P - 1) M into A[0, 0].

Three connections are generated: "spring" (q = [l1, l2, phi1, phi2]), "cable" (the m1-m2 link a
rigid rope of length l20: q = [l1, phi1, phi2]) and "none" (no m2: q = [l1, phi1], the swinging
Atwood machine with a moving pulley). For each: ``eom_<c>`` returning (A, b), ``jac_<c>`` with
the derivatives of A and b with respect to the state, f_1, f_2 and F_em (the Jacobian of the
right-hand side follows from them without a symbolic inverse), and ``energy_<c>``; for the
spring link also ``jac_spring_columns``, the same derivatives already contracted with q'' into
the right-hand sides of the Jacobian's eight acceleration columns, as scalars (the tangent
equations call it on every stage: no arrays). Plus ``pulley_tensions`` (P, Q and the
intermediate factors).

The right-hand sides are simplified before the code is generated (:func:`derive`): b = -e(q''
= 0) of the expanded Lagrange equations repeats every term once per mass and once per product
of trigonometric factors (sin^2 phi x + cos^2 phi x, both m1 and m2 terms), 3-7 times the
operations of its tidied form; the friction coupling joins b_0 afterwards, over one
denominator, unexpanded (expanded it would double b_0). ``tests/test_equations_simplified.py``
checks the generated functions against the unsimplified derivation (``simplified=False``).

Run ``python -m pendulab.models.derivation`` to regenerate ``models/generated/equations.py``;
``tests/test_generated.py`` fails if the checked-in file differs from a fresh derivation.
"""

from __future__ import annotations

import sys
from pathlib import Path

import sympy as sp

GENERATED = Path(__file__).parent / "generated" / "equations.py"

# parameters, in the order every generated function takes them after the state arguments
PARAM_NAMES = ("M", "m1", "m2", "l20", "k", "c", "g", "s", "Ln", "d1", "d2", "nd", "cs")

CONNECTIONS = {
    "spring": ("l1", "l2", "phi1", "phi2"),
    "cable": ("l1", "phi1", "phi2"),
    "none": ("l1", "phi1"),
}


def _symbols():
    P = {n: sp.Symbol(n, real=True) for n in PARAM_NAMES}
    full = ("l1", "l2", "phi1", "phi2")
    q = {n: sp.Symbol(n, real=True) for n in full}
    qd = {n: sp.Symbol(n + "_dot", real=True) for n in full}
    qdd = {n: sp.Symbol(n + "_ddot", real=True) for n in full}
    ex = {n: sp.Symbol(n, real=True) for n in ("X0", "X0_dot", "X0_ddot")}
    inp = {n: sp.Symbol(n, real=True) for n in ("F_em", "f1", "f2")}
    return P, q, qd, qdd, ex, inp


def pulley_factors(phi1, f1, f2, v1, v2, d1, d2):
    """T1 = P1 T0 + Q1 and T2 = P T0 + Q (symbolic), the two-pulley tension law."""
    w1 = sp.sqrt(2)  # sqrt(2 (1 - cos(pi/2)))
    w2 = sp.sqrt(2 * (1 - sp.sin(phi1)))  # wrap angle pi/2 - phi1 at the moving pulley
    k1, k2 = f1 * w1, f2 * w2
    P1 = (2 + k1) / (2 - k1)
    Q1 = 2 * d1 * v1 / (2 - k1)
    P2 = (2 + k2) / (2 - k2)
    Q2 = 2 * d2 * v2 / (2 - k2)
    return P1, Q1, P2 * P1, P2 * Q1 + Q2


def _lagrange_equations(connection: str):
    """(coordinates, mechanical Lagrange equations e_i = d/dt dL/dq_i' - dL/dq_i + dR/dq_i'
    (linear in q''), energy T + U) of one connection, without the pulley friction."""
    P, q, qd, qdd, ex, _ = _symbols()
    names = CONNECTIONS[connection]
    M, m1, m2, l20, k, c, g, s, Ln = (P[n] for n in ("M", "m1", "m2", "l20", "k", "c", "g",
                                                       "s", "Ln"))
    X0, X0d, X0dd = ex["X0"], ex["X0_dot"], ex["X0_ddot"]
    l1, phi1 = q["l1"], q["phi1"]
    l2 = q["l2"] if "l2" in names else sp.Integer(0)
    phi2 = q["phi2"] if "phi2" in names else sp.Integer(0)
    has_m2 = connection != "none"
    L2 = l20 + l2

    gen = [q[n] for n in names]
    gen_d = [qd[n] for n in names]
    gen_dd = [qdd[n] for n in names]

    r1 = sp.Matrix([X0 + l1 * sp.sin(phi1), l1 * sp.cos(phi1)])
    r2 = r1 + L2 * sp.Matrix([sp.sin(phi2), sp.cos(phi2)])

    def vel(r):
        return r.jacobian(gen) * sp.Matrix(gen_d) + r.diff(X0) * X0d

    v1, v2 = vel(r1), vel(r2)
    T = sp.Rational(1, 2) * M * (X0d + qd["l1"]) ** 2 + sp.Rational(1, 2) * m1 * v1.dot(v1)
    U = M * g * (X0 - Ln + l1 + s) - m1 * g * l1 * sp.cos(phi1)
    R = sp.Integer(0)
    if has_m2:
        T += sp.Rational(1, 2) * m2 * v2.dot(v2)
        U += -m2 * g * (l1 * sp.cos(phi1) + L2 * sp.cos(phi2))
    if connection == "spring":
        U += sp.Rational(1, 2) * k * l2**2
        R = sp.Rational(1, 2) * c * qd["l2"] ** 2
    Lag = T - U

    eqs = []
    for qi, qdi in zip(gen, gen_d):
        dL_dqd = sp.diff(Lag, qdi)
        ddt = sum(sp.diff(dL_dqd, a) * ad for a, ad in zip(gen, gen_d))
        ddt += sum(sp.diff(dL_dqd, ad) * add for ad, add in zip(gen_d, gen_dd))
        ddt += sp.diff(dL_dqd, X0) * X0d + sp.diff(dL_dqd, X0d) * X0dd
        eqs.append(ddt - sp.diff(Lag, qi) + sp.diff(R, qdi))
    return names, eqs, T + U


def _tidy(expr: sp.Expr, connection: str) -> sp.Expr:
    """A mechanical right-hand side in few operations: expanded, sin^2 + cos^2 = 1 and the
    products of the angles' sines and cosines folded into sin/cos(phi1 - phi2) (trigsimp),
    the sums m1 + m2 and l20 + l2 that the kinetic energy carries as one symbol each (where
    the connection has m2, l2), then collected on the masses. The raw b = -e(q'' = 0) repeats
    every term once per mass and once per product of trigonometric factors: 3-7 times the
    operations."""
    P, q, _, _, _, _ = _symbols()
    m1, m2, l20, l2 = P["m1"], P["m2"], P["l20"], q["l2"]
    names = CONNECTIONS[connection]
    grouped = {}
    if connection != "none":
        grouped[sp.Dummy("m12")] = (m1, m2)
    if "l2" in names:
        grouped[sp.Dummy("L2")] = (l20, l2)
    e = sp.trigsimp(sp.expand(expr))
    e = sp.expand(e.subs({u: total - other for total, (u, other) in grouped.items()}))
    e = sp.factor_terms(sp.collect(e, [*grouped, m2, P["M"]]))
    return e.subs({total: u + other for total, (u, other) in grouped.items()})


def _difference_angle_products(expr: sp.Expr) -> sp.Expr:
    """sin(phi1 - phi2) and cos(phi1 - phi2) as products of the angles' sines and cosines,
    which the equations compute anyway: four multiplications instead of a libm sincos."""
    _, q, _, _, _, _ = _symbols()
    phi1, phi2 = q["phi1"], q["phi2"]
    s1, c1, s2, c2 = sp.sin(phi1), sp.cos(phi1), sp.sin(phi2), sp.cos(phi2)
    return expr.xreplace({sp.sin(phi1 - phi2): s1 * c2 - c1 * s2,
                          sp.cos(phi1 - phi2): c1 * c2 + s1 * s2})


def derive(connection: str, simplified: bool = True):
    """(coordinates, A, b, energy) for one connection, friction loop closed.

    ``simplified``: each mechanical b_i tidied (:func:`_tidy`) before the friction coupling
    joins b_0 (expanded, the coupling's factors would multiply out: 280 -> 559 operations),
    A's entries simplified, and the difference angle's sine and cosine as products. Off: A
    and b straight from the Lagrange equations (the same functions; the test's yardstick).
    """
    P, q, qd, qdd, ex, inp = _symbols()
    names, eqs, energy = _lagrange_equations(connection)
    M, g = P["M"], P["g"]
    gen_dd = [qdd[n] for n in names]

    # generalized force on l1: F_em minus the friction tension jump T_R = (Pf - 1) T0 + Qf,
    # the loop closed exactly (T0 carries l1'')
    F_em, f1, f2 = inp["F_em"], inp["f1"], inp["f2"]
    v_o1 = P["cs"] * ex["X0_dot"] + qd["l1"]
    v_o2 = qd["l1"]
    _, _, Pf, Qf = pulley_factors(q["phi1"], f1, f2, v_o1, v_o2, P["d1"], P["d2"])
    T0n = M * g - F_em + P["nd"] * M * (ex["X0_ddot"] + qdd["l1"])
    if simplified:
        # Pf - 1 = 4 (k1 + k2) / D and Qf over the same D = (2 - k1)(2 - k2): one division,
        # and no 1 + O(kappa) - 1 cancellation at small friction
        jump_num, den = sp.fraction(sp.factor(Pf - 1))
        q_num, q_den = sp.fraction(sp.together(Qf))
        assert sp.expand(q_den - den) == 0
        coupling = F_em - (jump_num * T0n + q_num) / sp.expand(den)
    else:
        coupling = F_em - ((Pf - 1) * T0n + Qf)

    n = len(names)
    A = sp.zeros(n, n)
    b = sp.zeros(n, 1)
    zero = {a: 0 for a in gen_dd}
    for i, e in enumerate(eqs):
        # e is linear in the accelerations: A = d e / d q'', b = -e(q'' = 0)
        if simplified:
            for j, a in enumerate(gen_dd):
                A[i, j] = sp.simplify(sp.diff(e, a))
            b[i] = _tidy(-e.subs(zero), connection)
        else:
            full = e - coupling if i == 0 else e
            for j, a in enumerate(gen_dd):
                A[i, j] = sp.diff(full, a)
            b[i] = -full.subs(zero)
    if simplified:
        A[0, 0] -= sp.diff(coupling, qdd["l1"])
        b[0] += coupling.subs(zero)
        A, b = A.applyfunc(_difference_angle_products), b.applyfunc(_difference_angle_products)
    return names, A, b, energy


def _state_symbols(names):
    _, q, qd, _, _, _ = _symbols()
    return [q[n] for n in names] + [qd[n] for n in names]


def _emit(fname: str, args: list[str], outputs: list[tuple[str, sp.Expr | sp.Matrix]]) -> str:
    """One numba function returning the outputs (matrices as numpy arrays)."""
    from sympy.printing.pycode import pycode

    flat: list[sp.Expr] = []
    shapes = []
    for _, expr in outputs:
        if isinstance(expr, sp.MatrixBase | sp.NDimArray):
            arr = sp.Array(expr)
            if len(arr.shape) == 2 and arr.shape[1] == 1:  # column vectors become 1-D arrays
                arr = sp.Array(list(sp.flatten(arr.tolist())))
            shapes.append(arr.shape)
            flat.extend(list(sp.flatten(arr.tolist())))
        else:
            shapes.append(())
            flat.append(sp.sympify(expr))
    repl, reduced = sp.cse(flat, symbols=sp.numbered_symbols("x"), optimizations="basic")
    lines = ['@njit(cache=True, error_model="numpy")', f"def {fname}({', '.join(args)}):"]
    for sym, val in repl:
        lines.append(f"    {sym} = {pycode(val, fully_qualified_modules=True)}")
    pos = 0
    ret = []
    for (name, _), shape in zip(outputs, shapes):
        size = 1
        for d in shape:
            size *= d
        if shape == ():
            val = reduced[pos]
            # a structural zero as a float: every output one type, so a callee that takes
            # them (linalg.solve_sym4) is compiled once, not once more for int arguments
            text = repr(float(val)) if val.is_Integer else pycode(val,
                                                                 fully_qualified_modules=True)
            lines.append(f"    {name} = {text}")
        else:
            lines.append(f"    {name} = np.zeros({shape if len(shape) > 1 else shape[0]})")
            idx = 0
            for flat_i in range(size):
                val = reduced[pos + flat_i]
                if val != 0:
                    sub = []
                    rem = flat_i
                    for d in reversed(shape):
                        sub.append(rem % d)
                        rem //= d
                    sub = ", ".join(str(x) for x in reversed(sub))
                    lines.append(f"    {name}[{sub}] = "
                                 f"{pycode(val, fully_qualified_modules=True)}")
                idx += 1
        pos += size
        ret.append(name)
    lines.append(f"    return {', '.join(ret)}")
    return "\n".join(lines) + "\n"


def _emit_columns(fname: str, args: list[str], n: int, dA, db, dA_df, db_df, db_dF) -> str:
    """One numba function returning the right-hand sides of the Jacobian's acceleration
    columns as scalars: c[i, m] = db/dx_m - dA/dx_m q'' (+ the friction term in the l1'
    column, + the F_em term in the l1 column), column by column, for the given q'' (``q0`` ..),
    friction slopes ``df1``, ``df2`` (s/m) and ``dF_dyM`` (N/m).

    The sums are written out in the order of ``kernel._jacobian_arrays`` with the structural
    zeros as ``0.0`` factors (never folded away: 0 * q is not 0 for every q), so the result is
    that loop's to the last bit, without the five derivative arrays of ``jac_<c>``.
    """
    from sympy.printing.pycode import pycode

    # the entries in jac_<c>'s order: the same common subexpressions, the same arithmetic
    entries: dict[str, sp.Expr] = {}
    for i in range(n):
        for j in range(n):
            for m in range(2 * n):
                entries[f"dA_dy_{i}_{j}_{m}"] = dA[i, j, m]
    for i in range(n):
        for m in range(2 * n):
            entries[f"db_dy_{i}_{m}"] = db[i, m]
    for i in range(n):
        for j in range(n):
            for f in range(2):
                entries[f"dA_df_{i}_{j}_{f}"] = dA_df[i, j, f]
    for i in range(n):
        for f in range(2):
            entries[f"db_df_{i}_{f}"] = db_df[i, f]
    for i in range(n):
        entries[f"db_dF_{i}"] = db_dF[i]
    names = list(entries)
    repl, reduced = sp.cse([sp.sympify(entries[k]) for k in names],
                           symbols=sp.numbered_symbols("x"), optimizations="basic")
    cargs = args + [f"q{j}" for j in range(n)] + ["df1", "df2", "dF_dyM"]
    lines = ['@njit(cache=True, error_model="numpy")', f"def {fname}({', '.join(cargs)}):"]
    for sym, val in repl:
        lines.append(f"    {sym} = {pycode(val, fully_qualified_modules=True)}")
    value = {}
    for name, val in zip(names, reduced):
        if val == 0:
            value[name] = "0.0"
        else:
            lines.append(f"    {name} = {pycode(val, fully_qualified_modules=True)}")
            value[name] = name
    out = []
    for m in range(2 * n):
        for i in range(n):
            expr = value[f"db_dy_{i}_{m}"]
            for j in range(n):
                expr = f"({expr} - {value[f'dA_dy_{i}_{j}_{m}']} * q{j})"
            c = f"c{i}_{m}"
            lines.append(f"    {c} = {expr[1:-1]}")
            if m == n:  # the l1' column: the friction coefficients depend on the cable speeds
                acc = f"{value[f'db_df_{i}_0']} * df1 + {value[f'db_df_{i}_1']} * df2"
                lines.append(f"    acc = {acc}")
                for j in range(n):
                    lines.append(f"    acc = acc - ({value[f'dA_df_{i}_{j}_0']} * df1 + "
                                 f"{value[f'dA_df_{i}_{j}_1']} * df2) * q{j}")
                lines.append(f"    {c} = {c} + acc")
            if m == 0:  # the l1 column: F_em depends on yM = Ln - s - X0 - l1
                lines.append(f"    {c} = {c} + {value[f'db_dF_{i}']} * (-dF_dyM)")
            out.append(c)
    lines.append(f"    return ({', '.join(out)})")
    return "\n".join(lines) + "\n"


def generate() -> str:
    """The full text of ``models/generated/equations.py``."""
    P, q, qd, qdd, ex, inp = _symbols()
    pnames = list(PARAM_NAMES)
    header = [
        '"""GENERATED by models/derivation.py -- do not edit; regenerate with',
        "``python -m pendulab.models.derivation``. A test fails when this file drifts.",
        "",
        "State arguments: the connection's coordinates, then their rates. Parameters:",
        f"{', '.join(pnames)}.",
        '"""',
        "",
        "import math",
        "",
        "import numpy as np",
        "from numba import njit",
        "",
        f"PARAM_NAMES = {tuple(pnames)!r}",
        f"CONNECTIONS = {CONNECTIONS!r}",
    ]
    parts = ["\n".join(header)]
    for conn in CONNECTIONS:
        names, A, b, energy = derive(conn)
        state = _state_symbols(names)
        sargs = [str(x) for x in state]
        ins = ["X0_dot", "X0_ddot", "F_em", "f1", "f2"]
        args = sargs + ins + pnames
        parts.append(_emit(f"eom_{conn}", args, [("A", A), ("b", b)]))
        n = len(names)
        # the same as scalars (upper triangle of the symmetric A, then b): no array allocation
        # on the hot path of the right-hand side (see kernel.accelerations)
        upper = [(f"a{i}{j}", A[i, j]) for i in range(n) for j in range(i, n)]
        parts.append(_emit(f"eom_{conn}_scalars", args,
                           upper + [(f"b{i}", b[i]) for i in range(n)]))
        dA = sp.MutableDenseNDimArray.zeros(n, n, 2 * n)
        for i in range(n):
            for j in range(n):
                for m, ysym in enumerate(state):
                    dA[i, j, m] = sp.diff(A[i, j], ysym)
        db = b.jacobian(state)
        f1, f2, F_em = inp["f1"], inp["f2"], inp["F_em"]
        dA_df = sp.MutableDenseNDimArray.zeros(n, n, 2)
        for i in range(n):
            for j in range(n):
                dA_df[i, j, 0] = sp.diff(A[i, j], f1)
                dA_df[i, j, 1] = sp.diff(A[i, j], f2)
        db_df = b.jacobian([f1, f2])
        db_dF = b.diff(F_em)
        parts.append(_emit(f"jac_{conn}", args, [("dA_dy", dA), ("db_dy", db),
                                                 ("dA_df", dA_df), ("db_df", db_df),
                                                 ("db_dF", db_dF)]))
        if conn == "spring":
            parts.append(_emit_columns(f"jac_{conn}_columns", args, n, dA, db, dA_df, db_df,
                                       db_dF))
        eargs = sargs + ["X0", "X0_dot"] + pnames
        parts.append(_emit(f"energy_{conn}", eargs, [("E", energy)]))
    # the pulley law on its own, for tensions after the accelerations are known
    phi1, l1d = q["phi1"], qd["l1"]
    X0d = ex["X0_dot"]
    f1, f2 = inp["f1"], inp["f2"]
    d1, d2, cs = P["d1"], P["d2"], P["cs"]
    P1, Q1, P2, Q2 = pulley_factors(phi1, f1, f2, cs * X0d + l1d, l1d, d1, d2)
    parts.append(_emit("pulley_tensions", ["phi1", "l1_dot", "X0_dot", "f1", "f2", "d1",
                                           "d2", "cs"],
                       [("P1", P1), ("Q1", Q1), ("P2", P2), ("Q2", Q2)]))
    return "\n\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    text = generate()
    GENERATED.parent.mkdir(parents=True, exist_ok=True)
    GENERATED.write_text(text)
    # numba's on-disk cache of a caller does not notice a changed callee: drop it all
    for cache in Path(__file__).parent.rglob("__pycache__/*.nb[ic]"):
        cache.unlink()
    print(f"wrote {GENERATED} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
