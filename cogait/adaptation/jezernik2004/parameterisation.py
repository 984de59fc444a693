"""The trajectory parameterisation of Jezernik 2004, eq. (5):

    phi_i(t) = a_i * phi_i,gen(t / c_i) + d_i,     i = 1 (hip), 2 (knee)

a scales the amplitude, c stretches time (c > 1 is a slower gait), d offsets the angle [rad].
Hip and knee must share one period, so after each fit c_1 and c_2 are replaced by their weighted sum
c = w_1 c_1 + w_2 c_2 (section II-C, weights 0.5 by default); :meth:`TrajectoryParams.coupled` does that.

The parameter vector order everywhere is ``PARAM_NAMES`` = (a1, c1, d1, a2, c2, d2), d in radians
inside cogait and in degrees at the edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import ConfigError, check_finite, check_range
from cogait.gait.nominal import NominalGait, fourier_series
from cogait.gait.phase_table import D2F_COLUMN, D3F_COLUMN, DF_COLUMN, F_COLUMN, interpolate, lerp
from cogait.layout import Layout
from cogait.units import DEG_PER_RAD, RAD_PER_DEG

JOINTS = ("hip", "knee")
PARAM_NAMES = ("a1", "c1", "d1", "a2", "c2", "d2")
#: the packed parameters: (a, c, d) of each joint in turn
TRAJECTORY = Layout("trajectory", [("a1", ""), ("c1", ""), ("d1", "rad"), ("a2", ""), ("c2", ""), ("d2", "rad")])
#: per joint (hip, knee): the positions of a, c and d
A_INDEX = (TRAJECTORY.ix.a1, TRAJECTORY.ix.a2)
C_INDEX = (TRAJECTORY.ix.c1, TRAJECTORY.ix.c2)
D_INDEX = (TRAJECTORY.ix.d1, TRAJECTORY.ix.d2)

#: What any trajectory parameter may physically be (a therapist's bounds are narrower, see adaptation).
A_LIMITS = (0.3, 2.0)
C_LIMITS = (0.5, 2.0)
D_LIMITS_DEG = (-30.0, 30.0)


@dataclass(frozen=True)
class TrajectoryParams:
    """(a, c, d) for hip (1) and knee (2) of eq. (5); a, c dimensionless, d [rad]."""

    a1: float = 1.0
    c1: float = 1.0
    d1_rad: float = 0.0
    a2: float = 1.0
    c2: float = 1.0
    d2_rad: float = 0.0

    def __post_init__(self):
        for name, value in (("a1", self.a1), ("a2", self.a2)):
            check_range(name, value, *A_LIMITS)
        for name, value in (("c1", self.c1), ("c2", self.c2)):
            check_range(name, value, *C_LIMITS)
        for name, value in (("d1", self.d1_rad), ("d2", self.d2_rad)):
            check_range(name, value * DEG_PER_RAD, *D_LIMITS_DEG, unit="deg")

    @classmethod
    def from_array(cls, p: np.ndarray) -> TrajectoryParams:
        """From the packed (6,) array in PARAM_NAMES order, d in radians."""
        return cls(*(float(x) for x in p))

    @classmethod
    def from_degrees(cls, **values: float) -> TrajectoryParams:
        """From keyword values a1..d2 with d in degrees; keys left out stay nominal (1, 1, 0)."""
        unknown = set(values) - set(PARAM_NAMES)
        if unknown:
            key = sorted(unknown)[0]
            raise ConfigError(f"parameter '{key}'", key, "one of " + ", ".join(PARAM_NAMES))
        p = dict.fromkeys(PARAM_NAMES, 0.0) | {"a1": 1.0, "c1": 1.0, "a2": 1.0, "c2": 1.0}
        p.update({key: check_finite(key, value) for key, value in values.items()})
        return cls(p["a1"], p["c1"], p["d1"] * RAD_PER_DEG, p["a2"], p["c2"], p["d2"] * RAD_PER_DEG)

    def pack(self) -> np.ndarray:
        """(6,) float64 array in PARAM_NAMES order, d in radians."""
        return np.array([self.a1, self.c1, self.d1_rad, self.a2, self.c2, self.d2_rad])

    def to_degrees(self) -> dict[str, float]:
        """A plain dict a1..d2 with d in degrees (for JSON and reports)."""
        p = self.pack()
        return {
            name: float(v * DEG_PER_RAD if name.startswith("d") else v)
            for name, v in zip(PARAM_NAMES, p, strict=True)
        }

    def coupled(self, w1: float = 0.5, w2: float = 0.5) -> TrajectoryParams:
        """Hip and knee share one period: c_i <- w1 c1 + w2 c2 for both joints (section II-C)."""
        c = w1 * self.c1 + w2 * self.c2
        return TrajectoryParams(self.a1, c, self.d1_rad, self.a2, c, self.d2_rad)

    def angles(self, gait: NominalGait, t_s: np.ndarray) -> np.ndarray:
        """phi_1, phi_2 of eq. (5) at times ``t_s`` [s] from heel strike, shape (len(t), 2) [rad]."""
        return self.angles_and_rates(gait, t_s)[0]

    def angles_and_rates(self, gait: NominalGait, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (5) and its time derivative at ``t_s`` [s]: (angles [rad], rates [rad/s]), each (len(t), 2)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        p = self.pack().reshape(2, 3)
        q = np.empty((t.size, 2))
        qd = np.empty((t.size, 2))
        for j in range(2):
            a, c, d = p[j]
            f, df, _ = gait.derivatives(t / c)
            q[:, j] = a * f[:, j] + d
            qd[:, j] = a * df[:, j] / c
        return q, qd


@numba.njit(cache=True, nogil=True, inline="always")
def reference_with_jacobian(t, a, c, d, coeffs, period):
    """One joint of eq. (5) at time ``t`` [s] and its derivatives with respect to (a, c, d).

    Returns (q, qd, qdd, dq_da, dq_dc, dqd_da, dqd_dc, dqdd_da, dqdd_dc); dq/dd = 1 and the
    velocity and acceleration do not depend on d. ``coeffs`` is one joint's (2, K+1) Fourier table
    and ``period`` the nominal stride period T [s]; the phase is u = t / (c T).
    """
    ct = c * period
    u = t / ct
    f, df, d2f, d3f = fourier_series(u, coeffs)
    return _reference_terms(u, a, c, d, ct, f, df, d2f, d3f)


@numba.njit(cache=True, nogil=True, inline="always")
def _reference_terms(u, a, c, d, ct, f, df, d2f, d3f):
    """Eq. (5) and its (a, c) derivatives from phi_gen's phase derivatives at u = t / (c T)."""
    q = a * f + d
    qd = a * df / ct
    qdd = a * d2f / (ct * ct)
    dq_da = f
    dq_dc = -a * df * u / c
    dqd_da = df / ct
    dqd_dc = -a * (d2f * u + df) / (c * ct)
    dqdd_da = d2f / (ct * ct)
    dqdd_dc = -a * (d3f * u + 2.0 * d2f) / (c * ct * ct)
    return q, qd, qdd, dq_da, dq_dc, dqd_da, dqd_dc, dqdd_da, dqdd_dc


@numba.njit(cache=True, nogil=True, inline="always")
def reference_with_jacobian_table(t, a, c, d, table, joint, period):
    """:func:`reference_with_jacobian` for ``joint`` (0 hip, 1 knee) with phi_gen and its derivatives
    interpolated in the gait's phase table (:mod:`cogait.gait.phase_table`): what the fits use."""
    ct = c * period
    u = t / ct
    i, w = interpolate(table, u - math.floor(u))
    f = lerp(table, i, w, F_COLUMN[joint])
    df = lerp(table, i, w, DF_COLUMN[joint])
    d2f = lerp(table, i, w, D2F_COLUMN[joint])
    d3f = lerp(table, i, w, D3F_COLUMN[joint])
    return _reference_terms(u, a, c, d, ct, f, df, d2f, d3f)
