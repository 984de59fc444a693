"""Small symmetric positive definite systems solved by Cholesky, for the compiled kernels: a mass matrix, the
Delassus matrix of a contact, a Gauss-Newton step's normal equations, a Lyapunov matrix.

For n of ten or less a loop in the kernel is several times faster than ``np.linalg.solve``, which copies to
Fortran order and pivots through LAPACK for every call; and a factor can serve several right-hand sides.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def factor_in_place(m):
    """Overwrite the lower triangle of the SPD (n, n) ``m`` with its Cholesky factor L (m = L L^T); False where a
    pivot is not positive (``m`` then partly overwritten)."""
    n = m.shape[0]
    for j in range(n):
        d = m[j, j]
        for k in range(j):
            d -= m[j, k] * m[j, k]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        m[j, j] = d
        for i in range(j + 1, n):
            s = m[i, j]
            for k in range(j):
                s -= m[i, k] * m[j, k]
            m[i, j] = s / d
    return True


@numba.njit(cache=True, nogil=True)
def cholesky(a):
    """The Cholesky factor of the SPD ``a`` in a new array's lower triangle; all NaN where ``a`` is not positive
    definite (or holds a NaN), so that every solve with it is NaN rather than wrong. Only ``a``'s lower triangle
    is read: symmetry is the caller's to ensure, as for any Cholesky solver."""
    out = a.copy()
    if not factor_in_place(out):
        out[:, :] = np.nan
    return out


@numba.njit(cache=True, nogil=True)
def solve_factored_into(l, b, x):
    """x (n,) of L L^T x = b, L the lower triangle of ``l`` (a factor from :func:`factor_in_place`): forward into
    x, then back over it."""
    n = l.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= l[i, k] * x[k]
        x[i] = s / l[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= l[k, i] * x[k]
        x[i] = s / l[i, i]


@numba.njit(cache=True, nogil=True)
def solve_factored(l, b):
    """x (n,) of L L^T x = b (:func:`solve_factored_into`)."""
    x = np.empty(l.shape[0])
    solve_factored_into(l, b, x)
    return x


@numba.njit(cache=True, nogil=True)
def solve_factored_columns(l, b):
    """X (n, m) of L L^T X = B, column by column (:func:`solve_factored_into` on the columns in place)."""
    out = np.empty(b.shape)
    for c in range(b.shape[1]):
        solve_factored_into(l, b[:, c], out[:, c])
    return out


@numba.njit(cache=True, nogil=True)
def cholesky_solve(a, b):
    """x (n,) of a x = b for the SPD ``a`` (NaN where it is not positive definite)."""
    return solve_factored(cholesky(a), b)


@numba.njit(cache=True, nogil=True)
def cholesky_solve_columns(a, b):
    """X (n, m) of a X = B for the SPD ``a`` (NaN where it is not positive definite)."""
    return solve_factored_columns(cholesky(a), b)
