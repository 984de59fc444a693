"""The compiled kernels' small products against numpy's."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.small_products import dot, matmul, matvec, matvec_t


@pytest.mark.parametrize(("m", "n", "p"), [(1, 1, 1), (2, 7, 3), (6, 12, 6), (7, 7, 7)])
def test_the_products_are_numpys(m, n, p):
    """a x, a^T y, a b and x . x equal numpy's to rounding, for contiguous, transposed and sliced operands."""
    rng = np.random.default_rng(m * 100 + n * 10 + p)
    a, b = rng.standard_normal((m, n)), rng.standard_normal((n, p))
    x, y, z = rng.standard_normal(n), rng.standard_normal(m), rng.standard_normal(p)
    np.testing.assert_allclose(matvec(a, x), a @ x, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(matvec_t(a, y), a.T @ y, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(matmul(a, b), a @ b, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(matvec(b.T, x), b.T @ x, rtol=1e-13, atol=1e-14)  # a transposed view
    np.testing.assert_allclose(matvec(b[:, :1], z[:1]), b[:, :1] @ z[:1], rtol=1e-13, atol=1e-14)  # a slice
    assert dot(x, x) == pytest.approx(float(x @ x), rel=1e-13)
