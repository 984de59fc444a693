"""Products of small dense matrices and vectors for the compiled kernels: plain loops.

numba compiles ``a @ b`` on float arrays to a BLAS call, which checks its operands' layout and, for a transposed or
sliced operand, copies it first: about 0.15-0.25 us a call on this project's host, whatever the size. A 6 x 7
product is some 40 multiply-adds, a few nanoseconds. The exoskeleton's control period makes some forty such
products (its plant's four accelerations, the controller's constraints and torques), which cost more than its mass
matrices did.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def matvec(a, x):
    """a x (m,) for ``a`` (m, n), ``x`` (n,)."""
    m, n = a.shape
    out = np.empty(m)
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += a[i, j] * x[j]
        out[i] = s
    return out


@numba.njit(cache=True, nogil=True)
def matvec_t(a, x):
    """a^T x (n,) for ``a`` (m, n), ``x`` (m,), without forming a^T."""
    m, n = a.shape
    out = np.zeros(n)
    for i in range(m):
        xi = x[i]
        for j in range(n):
            out[j] += a[i, j] * xi
    return out


@numba.njit(cache=True, nogil=True)
def matmul(a, b):
    """a b (m, p) for ``a`` (m, n), ``b`` (n, p)."""
    m, n = a.shape
    p = b.shape[1]
    out = np.zeros((m, p))
    for i in range(m):
        for k in range(n):
            aik = a[i, k]
            for j in range(p):
                out[i, j] += aik * b[k, j]
    return out


@numba.njit(cache=True, nogil=True)
def dot(x, y):
    """x . y for two vectors of one length."""
    s = 0.0
    for i in range(x.shape[0]):
        s += x[i] * y[i]
    return s
