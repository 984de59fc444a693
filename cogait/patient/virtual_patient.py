"""The seed's virtual patient (Jezernik 2004, section II-G): the active patient torque comes from a
spring-damper coupling between the motion the patient wants and the actual motion,

    tau_PAT,ACT = K (q_des - q) + D (q_des_dot - q_dot),
    q_des,i(t) = a_i,des phi_i,gen(t / c_i,des) + d_i,des        (eq. 5 with the patient's own a, c, d)

and the patient's passive leg masses ride in the plant. The patient follows the reference (no
active torque) for the first ``onset_stride`` strides, then acts (section II-I's protocol).

Timing choice: the patient's clock restarts at each heel strike of the leg, so its desired curve is
exactly a phi(t / c) + d from heel strike (the curve the error metric compares against). When its
preferred period differs from the robot's, the last ``resync_fraction`` of the robot's stride warps
the patient's phase smoothly (C1) back to heel strike, as a person walking in a driven orthosis
re-synchronises at heel strike; without the warp the desired angle would jump there. A leg walks
one stride period, so the desired c1 and c2 are coupled as the reference's are (:attr:`walked`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from cogait.body.anthropometry import TABLES, Person
from cogait.errors import ConfigError, check_choice, check_nonnegative, check_range
from cogait.gait.parameterisation import TrajectoryParams


@dataclass(frozen=True)
class VirtualPatient:
    """A patient who wants the gait ``desired`` and pushes toward it through a spring-damper.

    Stiffness [N m/rad] and damping [N m s/rad] per joint set the magnitude of the active torque; the
    defaults give 5-15 N m for the seed's Fig. 5 example, the order of what Lokomat users produce.
    The true leg segments come from ``segment_table`` for ``person``, scattered per patient by
    +-``segment_scatter`` (uniform) with the seed ``seed``, so a controller's model never matches.
    """

    desired: TrajectoryParams = field(default_factory=TrajectoryParams)
    hip_stiffness_nm_per_rad: float = 150.0
    knee_stiffness_nm_per_rad: float = 80.0
    hip_damping_nm_s_per_rad: float = 5.0
    knee_damping_nm_s_per_rad: float = 2.5
    onset_stride: int = 30
    resync_fraction: float = 0.2
    person: Person = field(default_factory=Person)
    segment_table: str = "winter"
    segment_scatter: float = 0.10

    def __post_init__(self):
        for name in ("hip_stiffness_nm_per_rad", "knee_stiffness_nm_per_rad"):
            check_nonnegative(name, getattr(self, name), "N m/rad")
        for name in ("hip_damping_nm_s_per_rad", "knee_damping_nm_s_per_rad"):
            check_nonnegative(name, getattr(self, name), "N m s/rad")
        if not isinstance(self.onset_stride, int) or self.onset_stride < 0:
            raise ConfigError("onset_stride", self.onset_stride, "an integer >= 0", "strides")
        check_range("resync_fraction", self.resync_fraction, 0.0, 0.5, low_open=True)
        check_choice("segment_table", self.segment_table, TABLES)
        check_range("segment_scatter", self.segment_scatter, 0.0, 0.5)

    @property
    def walked(self) -> TrajectoryParams:
        """The desired gait as the patient can walk it: one stride period, c = (c1 + c2) / 2."""
        return self.desired.coupled()

    def pack(self) -> np.ndarray:
        """[a1, c, d1, a2, c, d2 (walked), K_hip, K_knee, D_hip, D_knee, resync_fraction]."""
        return np.concatenate([
            self.walked.pack(),
            [self.hip_stiffness_nm_per_rad, self.knee_stiffness_nm_per_rad,
             self.hip_damping_nm_s_per_rad, self.knee_damping_nm_s_per_rad, self.resync_fraction],
        ])


@numba.njit(cache=True, nogil=True, inline="always")
def patient_phase(u, ratio, window):
    """Patient phase v(u) [cycles] and dv/du for leg phase u in [0, 1).

    ``ratio`` = robot stride duration / patient's preferred stride duration; v = ratio * u until the
    last ``window`` of the stride, then a smoothstep blend makes v(1) = 1 with dv/du = ratio at both
    ends, so the desired motion is continuous in angle and velocity across heel strike.
    """
    start = 1.0 - window
    if u <= start or ratio == 1.0:
        return ratio * u, ratio
    inv_window = 1.0 / window
    x = (u - start) * inv_window
    blend = x * x * (3.0 - 2.0 * x)
    dblend = 6.0 * x * (1.0 - x) * inv_window
    return ratio * u + (1.0 - ratio) * blend, ratio + (1.0 - ratio) * dblend


@numba.njit(cache=True, nogil=True)
def patient_phases(u, ratio, window):
    """:func:`patient_phase` for an array of leg phases: (v, dv/du) arrays."""
    v = np.empty_like(u)
    dv = np.empty_like(u)
    for i in range(u.shape[0]):
        v[i], dv[i] = patient_phase(u[i], ratio, window)
    return v, dv
