"""The nominal physiological hip and knee trajectory phi_gen as a smooth periodic function of phase.

phi_gen is the 8-harmonic Fourier series fitted to one adult stride of Winter (2009) Appendix A
(``cogait/data/winter2009_single_subject_fourier_fit_8harm_DERIVED.csv``; phase 0 = right heel strike):

    phi(u) = a_0 + sum_k [a_k cos(2 pi k u) + b_k sin(2 pi k u)],   u = t / T in cycles

Derivatives are analytic. Winter's subject walked a 0.987-s stride; the Lokomat walks slower, about a
2-s stride (Jezernik 2004, section II-I), and the shape is kept and stretched to ``stride_period_s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numba
import numpy as np

from cogait.data import load_table
from cogait.errors import check_range
from cogait.units import RAD_PER_DEG

FOURIER_FILE = "winter2009_single_subject_fourier_fit_8harm_DERIVED.csv"
TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, nogil=True, inline="always")
def fourier_series(u, coeffs):
    """Series value and first three derivatives with respect to phase ``u`` [cycles].

    ``coeffs`` has shape (2, K+1): row 0 the cosine terms a_k, row 1 the sine terms b_k (b_0 unused).
    The harmonics come from one sin/cos pair by the angle-addition recurrence, which keeps the
    1-kHz loop cheap.
    """
    c1 = math.cos(TWO_PI * u)
    s1 = math.sin(TWO_PI * u)
    ck = 1.0
    sk = 0.0
    f = coeffs[0, 0]
    df = 0.0
    d2f = 0.0
    d3f = 0.0
    for k in range(1, coeffs.shape[1]):
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        w = TWO_PI * k
        a = coeffs[0, k]
        b = coeffs[1, k]
        f += a * ck + b * sk
        df += w * (b * ck - a * sk)
        d2f -= w * w * (a * ck + b * sk)
        d3f -= w * w * w * (b * ck - a * sk)
    return f, df, d2f, d3f


@numba.njit(cache=True, nogil=True, inline="always")
def fourier_pair(c1, s1, coeffs_a, coeffs_b):
    """Two series (e.g. hip and knee) at one phase, from cos and sin of 2 pi u, with their first two
    phase derivatives: (f_a, df_a, d2f_a, f_b, df_b, d2f_b). No trigonometric call: the 1-kHz loop
    passes cos/sin it already has (the left leg's are the right leg's negated)."""
    ck = 1.0
    sk = 0.0
    fa = coeffs_a[0, 0]
    dfa = 0.0
    d2fa = 0.0
    fb = coeffs_b[0, 0]
    dfb = 0.0
    d2fb = 0.0
    for k in range(1, coeffs_a.shape[1]):
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        w = TWO_PI * k
        ca = coeffs_a[0, k] * ck + coeffs_a[1, k] * sk
        sa = coeffs_a[1, k] * ck - coeffs_a[0, k] * sk
        cb = coeffs_b[0, k] * ck + coeffs_b[1, k] * sk
        sb = coeffs_b[1, k] * ck - coeffs_b[0, k] * sk
        fa += ca
        dfa += w * sa
        d2fa -= w * w * ca
        fb += cb
        dfb += w * sb
        d2fb -= w * w * cb
    return fa, dfa, d2fa, fb, dfb, d2fb


@lru_cache(maxsize=1)
def _load_winter_coefficients() -> np.ndarray:
    """The Winter Fourier coefficients (2, 2, K+1) [rad], read once (read-only)."""
    table = load_table(FOURIER_FILE)
    n_harm = 1 + max(int(k) for k in table.column("harmonic_k"))
    coeffs = np.zeros((2, 2, n_harm))
    for joint_index, joint in enumerate(("hip", "knee")):
        for row in table.rows:
            rec = dict(zip(table.columns, row, strict=True))
            if rec["joint"] != joint:
                continue
            k = int(rec["harmonic_k"])
            coeffs[joint_index, 0, k] = float(rec["a_k_deg"]) * RAD_PER_DEG
            coeffs[joint_index, 1, k] = float(rec["b_k_deg"]) * RAD_PER_DEG
    coeffs.setflags(write=False)
    return coeffs


@dataclass(frozen=True)
class NominalGait:
    """phi_gen for hip and knee [rad] over a stride of ``stride_period_s`` [s].

    ``coefficients`` has shape (2 joints: hip, knee; 2: cos, sin; K+1 harmonics) in radians.
    """

    stride_period_s: float = 2.0
    coefficients: np.ndarray = field(default_factory=_load_winter_coefficients, repr=False)

    def __post_init__(self):
        check_range("stride_period_s", self.stride_period_s, 0.5, 10.0, "s")
        c = np.ascontiguousarray(self.coefficients, dtype=np.float64)
        if c.ndim != 3 or c.shape[:2] != (2, 2):
            raise ValueError(f"coefficients: shape {c.shape}; allowed (2, 2, K+1)")
        c.setflags(write=False)
        object.__setattr__(self, "coefficients", c)

    def pack(self) -> np.ndarray:
        """The coefficient array the kernels take, shape (2, 2, K+1) [rad]."""
        return self.coefficients

    def angles(self, t_s: np.ndarray) -> np.ndarray:
        """phi_gen at times ``t_s`` [s] from heel strike, shape (len(t), 2) [rad]."""
        return self.derivatives(t_s)[0]

    def derivatives(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """phi_gen, d/dt and d2/dt2 at ``t_s`` [s]: three arrays of shape (len(t), 2) [rad, rad/s, rad/s2]."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        u = t / self.stride_period_s
        k = np.arange(self.coefficients.shape[2])
        w = TWO_PI * k
        ang = np.outer(u, w)
        cos, sin = np.cos(ang), np.sin(ang)
        a = self.coefficients[:, 0, :]  # (2, K+1)
        b = self.coefficients[:, 1, :]
        f = cos @ a.T + sin @ b.T
        df = (cos * w) @ b.T - (sin * w) @ a.T
        d2f = -((cos * w**2) @ a.T + (sin * w**2) @ b.T)
        inv_t = 1.0 / self.stride_period_s
        return f, df * inv_t, d2f * inv_t**2
