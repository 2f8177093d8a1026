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
