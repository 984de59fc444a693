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

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.body.anthropometry import TABLES, Person
from cogait.errors import ConfigError, check_choice, check_nonnegative, check_range
from cogait.gait.phase_table import interpolate
from cogait.layout import Layout
from cogait.models.two_link import L1, L2
from cogait.patient.brace_coupling import brace_torque

#: the packed patient (:meth:`VirtualPatient.pack`): the walked desired gait of eq. (5), the spring-damper and timing
PATIENT = Layout("patient", [
    ("desired_hip_a", ""), ("desired_hip_c", ""), ("desired_hip_d", "rad"),
    ("desired_knee_a", ""), ("desired_knee_c", ""), ("desired_knee_d", "rad"),
    ("hip_stiffness", "N m/rad"), ("knee_stiffness", "N m/rad"), ("hip_damping", "N m s/rad"),
    ("knee_damping", "N m s/rad"), ("resync_window", ""), ("preferred_stride", "s"),
    ("coupling", ""), ("thigh_brace_stiffness", "N/m"), ("shank_brace_stiffness", "N/m"),
    ("thigh_brace_damping", "N s/m"), ("shank_brace_damping", "N s/m"), ("thigh_cuff", ""), ("shank_cuff", "")])
_IX = PATIENT.ix
COUPLINGS = ("joint", "brace")
JOINT_COUPLING, BRACE_COUPLING = range(2)
#: the VirtualPatient fields each coupling reads
COUPLING_FIELDS = {
    "joint": frozenset({"hip_stiffness_nm_per_rad", "knee_stiffness_nm_per_rad", "hip_damping_nm_s_per_rad",
                        "knee_damping_nm_s_per_rad"}),
    "brace": frozenset({"thigh_brace_stiffness_n_per_m", "shank_brace_stiffness_n_per_m",
                        "thigh_brace_damping_n_s_per_m", "shank_brace_damping_n_s_per_m", "thigh_cuff_fraction",
                        "shank_cuff_fraction"}),
}
STIFFNESS_HIP, STIFFNESS_KNEE, DAMPING_HIP, DAMPING_KNEE = (_IX.hip_stiffness, _IX.knee_stiffness, _IX.hip_damping,
                                                            _IX.knee_damping)
WINDOW, PREFERRED_STRIDE = _IX.resync_window, _IX.preferred_stride


@dataclass(frozen=True)
class VirtualPatient:
    """A patient who wants the gait ``desired`` and pushes toward it through spring-dampers.

    ``coupling`` "joint": a spring-damper per joint, stiffness [N m/rad] and damping [N m s/rad]; the
    defaults give 5-15 N m for the seed's Fig. 5 example, the order of what Lokomat users produce.
    ``coupling`` "brace" (the seed's, section II-G): a spring-damper at each brace, [N/m] and [N s/m], the
    cuffs at ``thigh_cuff_fraction`` of the thigh from the hip and ``shank_cuff_fraction`` of the shank
    from the knee (:mod:`cogait.patient.brace_coupling`). Their defaults stiffen the hip, linearised
    at the straight leg, about as the joint springs do (138 N m/rad against 150); the shank cuff's lever
    makes the knee's own stiffness a tenth of that (14 N m/rad) and couples the joints (-42 N m/rad).
    The true leg segments come from ``segment_table`` for ``person``, scattered per leg by
    +-``segment_scatter`` (uniform, drawn from the trial's seed), so a controller's model never matches.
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
    coupling: str = "joint"
    thigh_brace_stiffness_n_per_m: float = 300.0
    shank_brace_stiffness_n_per_m: float = 300.0
    thigh_brace_damping_n_s_per_m: float = 10.0
    shank_brace_damping_n_s_per_m: float = 10.0
    thigh_cuff_fraction: float = 0.5
    shank_cuff_fraction: float = 0.5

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
        check_choice("coupling", self.coupling, COUPLINGS)
        for name in ("thigh_brace_stiffness_n_per_m", "shank_brace_stiffness_n_per_m"):
            check_nonnegative(name, getattr(self, name), "N/m")
        for name in ("thigh_brace_damping_n_s_per_m", "shank_brace_damping_n_s_per_m"):
            check_nonnegative(name, getattr(self, name), "N s/m")
        for name in ("thigh_cuff_fraction", "shank_cuff_fraction"):
            check_range(name, getattr(self, name), 0.0, 1.0, low_open=True)

    def unused_fields(self) -> frozenset[str]:
        """The fields of the coupling not in force (the other coupling's springs)."""
        return frozenset().union(*(f for name, f in COUPLING_FIELDS.items() if name != self.coupling))

    @property
    def walked(self) -> TrajectoryParams:
        """The desired gait as the patient can walk it: one stride period, c = (c1 + c2) / 2."""
        return self.desired.coupled()

    def pack(self, stride_period_s: float) -> np.ndarray:
        """The PATIENT array for a nominal stride period [s]: the walked desired gait, the coupling's gains (the
        other coupling's zero), the resync fraction and the preferred stride duration [s]."""
        w = self.walked
        joint = 1.0 if self.coupling == "joint" else 0.0
        brace = 1.0 - joint
        return PATIENT.pack(desired_hip_a=w.a1, desired_hip_c=w.c1, desired_hip_d=w.d1_rad, desired_knee_a=w.a2,
                            desired_knee_c=w.c2, desired_knee_d=w.d2_rad,
                            hip_stiffness=joint * self.hip_stiffness_nm_per_rad,
                            knee_stiffness=joint * self.knee_stiffness_nm_per_rad,
                            hip_damping=joint * self.hip_damping_nm_s_per_rad,
                            knee_damping=joint * self.knee_damping_nm_s_per_rad, resync_window=self.resync_fraction,
                            preferred_stride=w.c1 * stride_period_s, coupling=COUPLINGS.index(self.coupling),
                            thigh_brace_stiffness=brace * self.thigh_brace_stiffness_n_per_m,
                            shank_brace_stiffness=brace * self.shank_brace_stiffness_n_per_m,
                            thigh_brace_damping=brace * self.thigh_brace_damping_n_s_per_m,
                            shank_brace_damping=brace * self.shank_brace_damping_n_s_per_m,
                            thigh_cuff=self.thigh_cuff_fraction, shank_cuff=self.shank_cuff_fraction)


MAX_RATIO = 3.0  # above this no smooth, monotone re-synchronisation exists within one stride


@numba.njit(cache=True, nogil=True, inline="always")
def patient_phase(u, ratio, window):
    """Patient phase v(u) [cycles] and dv/du for leg phase u in [0, 1).

    ``ratio`` = robot stride duration / patient's preferred stride duration; v = ratio * u until the
    last ``window`` of the stride, then a smoothstep blend makes v(1) = 1 with dv/du = ratio at both
    ends, so the desired motion is continuous in angle and velocity across heel strike. A patient
    faster than the robot (ratio > 1) slows down in the window; the window widens to
    1.5 (1 - 1/ratio) when needed so that v never runs backwards (dv/du >= 0), and ratio is capped at
    MAX_RATIO, where the window is the whole stride.
    """
    if ratio == 1.0:
        return u, 1.0
    ratio = min(ratio, MAX_RATIO)
    if ratio > 1.0:
        window = min(max(window, 1.5 * (1.0 - 1.0 / ratio)), 1.0)
    start = 1.0 - window
    if u <= start:
        return ratio * u, ratio
    inv_window = 1.0 / window
    x = (u - start) * inv_window
    blend = x * x * (3.0 - 2.0 * x)
    dblend = 6.0 * x * (1.0 - x) * inv_window
    return ratio * u + (1.0 - ratio) * blend, ratio + (1.0 - ratio) * dblend


@numba.njit(cache=True, nogil=True, inline="always")
def desired_motion(u, rate, ratio, table, patient):
    """The patient's desired hip and knee angle [rad] and velocity [rad/s] at leg phase u.

    ``rate`` is du/dt [1/s] of the robot's stride, ``ratio`` as in :func:`patient_phase`, ``table`` the
    nominal gait's phase table, ``patient`` the array of :meth:`VirtualPatient.pack`. Returns
    (q_hip, q_knee, qd_hip, qd_knee).
    """
    v, dv = patient_phase(u, ratio, patient[WINDOW])
    i, w = interpolate(table, v if v < 1.0 else v - 1.0)
    f_h = table[i, 0] + w * (table[i + 1, 0] - table[i, 0])
    f_k = table[i, 3] + w * (table[i + 1, 3] - table[i, 3])
    df_h = table[i, 1] + w * (table[i + 1, 1] - table[i, 1])
    df_k = table[i, 4] + w * (table[i + 1, 4] - table[i, 4])
    scale = dv * rate
    a_h, d_h, a_k, d_k = patient[_IX.desired_hip_a], patient[_IX.desired_hip_d], patient[_IX.desired_knee_a], \
        patient[_IX.desired_knee_d]
    return a_h * f_h + d_h, a_k * f_k + d_k, a_h * df_h * scale, a_k * df_k * scale


@numba.njit(cache=True, nogil=True, inline="always")
def active_torque(q_desired, qd_desired, q, qd, stiffness, damping):
    """The patient's active torque of one joint [N m]: the spring-damper K (q_des - q) + D (q_des_dot - q_dot)
    between the motion it wants and the actual motion (section II-G)."""
    return stiffness * (q_desired - q) + damping * (qd_desired - qd)


@numba.njit(cache=True, nogil=True, inline="always")
def patient_torque(des1, des2, desd1, desd2, q1, q2, qd1, qd2, patient, leg):
    """The active torques (hip, knee) [N m] of one leg (packed ``leg``, :data:`cogait.models.two_link.LEG`) between
    the desired motion (des, desd) and the actual one (q, qd) [rad, rad/s], through the patient's coupling."""
    if patient[_IX.coupling] == BRACE_COUPLING:
        return brace_torque(des1, des2, desd1, desd2, q1, q2, qd1, qd2, leg[L1], patient[_IX.thigh_cuff] * leg[L1],
                            patient[_IX.shank_cuff] * leg[L2], patient[_IX.thigh_brace_stiffness],
                            patient[_IX.shank_brace_stiffness], patient[_IX.thigh_brace_damping],
                            patient[_IX.shank_brace_damping])
    return (active_torque(des1, desd1, q1, qd1, patient[STIFFNESS_HIP], patient[DAMPING_HIP]),
            active_torque(des2, desd2, q2, qd2, patient[STIFFNESS_KNEE], patient[DAMPING_KNEE]))


@numba.njit(cache=True, nogil=True)
def desired_profile(u, rate, ratio, table, patient):
    """:func:`desired_motion` for an array of leg phases: (q, q_dot) arrays of shape (m, 2)."""
    q = np.empty((u.shape[0], 2))
    qd = np.empty((u.shape[0], 2))
    for k in range(u.shape[0]):
        q[k, 0], q[k, 1], qd[k, 0], qd[k, 1] = desired_motion(u[k], rate, ratio, table, patient)
    return q, qd


@numba.njit(cache=True, nogil=True)
def patient_torque_profile(q_desired, qd_desired, q, qd, patient, leg):
    """:func:`patient_torque` along arrays (m, 2) of desired and actual angles and velocities: (m, 2) [N m]."""
    out = np.empty((q.shape[0], 2))
    for k in range(q.shape[0]):
        out[k, 0], out[k, 1] = patient_torque(q_desired[k, 0], q_desired[k, 1], qd_desired[k, 0], qd_desired[k, 1],
                                              q[k, 0], q[k, 1], qd[k, 0], qd[k, 1], patient, leg)
    return out


@numba.njit(cache=True, nogil=True)
def patient_phases(u, ratio, window):
    """:func:`patient_phase` for an array of leg phases: (v, dv/du) arrays."""
    v = np.empty_like(u)
    dv = np.empty_like(u)
    for i in range(u.shape[0]):
        v[i], dv[i] = patient_phase(u[i], ratio, window)
    return v, dv
