"""The kernels' small solver against numpy.linalg.solve (the library it replaces)."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from pendulab.models.linalg import solve_small


@given(st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_solve_small_matches_numpy(n, seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) + n * np.eye(n) * rng.uniform(0, 2)
    b = rng.normal(size=n)
    if abs(np.linalg.det(A)) < 1e-6:
        return
    x = solve_small(A, b)
    np.testing.assert_allclose(A @ x, b, atol=1e-10 * (1 + np.abs(A).sum() * np.abs(x).max()))
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-8, atol=1e-10)


def test_solve_small_needs_pivoting_and_flags_singular():
    A = np.array([[0.0, 1.0], [1.0, 0.0]])
    np.testing.assert_allclose(solve_small(A, np.array([2.0, 3.0])), [3.0, 2.0])
    assert np.all(np.isnan(solve_small(np.zeros((3, 3)), np.ones(3))))


@given(st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_spd_solver_matches_numpy_and_falls_back(n, seed):
    from pendulab.models.linalg import solve_spd_inplace

    rng = np.random.default_rng(seed)
    B = rng.normal(size=(n, n))
    A = B @ B.T + 0.1 * np.eye(n)
    b = rng.normal(size=n)
    np.testing.assert_allclose(solve_spd_inplace(A.copy(), b.copy()), np.linalg.solve(A, b),
                               rtol=1e-8, atol=1e-9)
    if n > 1:  # not positive definite: a zero leading pivot needs the pivoting fallback
        C = A.copy()
        C[0, 0] = 0.0
        if abs(np.linalg.det(C)) > 1e-6:
            np.testing.assert_allclose(solve_spd_inplace(C.copy(), b.copy()),
                                       np.linalg.solve(C, b), rtol=1e-7, atol=1e-8)


@given(st.integers(2, 4), st.integers(0, 2**32 - 1), st.booleans())
def test_scalar_symmetric_solvers(n, seed, definite):
    from pendulab.models.linalg import solve_sym2, solve_sym3, solve_sym4

    rng = np.random.default_rng(seed)
    B = rng.normal(size=(n, n))
    A = B @ B.T + 0.1 * np.eye(n) if definite else B + B.T
    if abs(np.linalg.det(A)) < 1e-3:
        return
    b = rng.normal(size=n)
    upper = [A[i, j] for i in range(n) for j in range(i, n)]
    x = {2: solve_sym2, 3: solve_sym3, 4: solve_sym4}[n](*upper, *b)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-7, atol=1e-9)
