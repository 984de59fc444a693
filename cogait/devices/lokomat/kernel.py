"""The bilateral Lokomat closed loop at 1 kHz for one stride: a numba kernel.

Per sample and leg: reference of eq. (5) (a and d blended smoothly from the previous stride's set over
the first ``blend_n`` samples so that an update never steps the reference angle), the virtual patient's
desired motion and active torque, sensors with noise, PD (eq. 2) or impedance (eq. 17) control, the
drive of eq. (1b) with its reflected rotor inertia, joint friction, optional treadmill torque, and the
true orthosis + patient dynamics of eq. (1a), integrated by semi-implicit Euler with ``n_sub``
substeps per control sample.

Built for the CPU's parallelism: the two legs are independent, so each sample steps both in one SIMD
register, lane 0 right and lane 1 left (:mod:`cogait.models.lanes`; the models' inline kernels run on
such pairs unchanged). The per-sample code has no branch (the controller's mode reaches :func:`_stride`
as a constant; the treadmill and the patient's onset act through factors), and
the plant's serial chain (angle -> K_T -> drive torque -> acceleration -> angle) adds its late terms
last. Each angle's sine and cosine are carried along and rotated by each step's small increment
(:mod:`cogait.models.rotation`), and so are its linkage angle's (for K_T) and the reference's (for
the feedforward torque); all are re-anchored exactly at the stride start.

Time on the grid is t_k = k dt from the right heel strike; the right leg's phase is u = k / n and the
left leg's u + 0.5 (mod 1), as in the stride's :mod:`profile`. Outputs are per-phase-bin sums of the
measured drive torque in each leg's own phase (for estimation and adaptation), the sum of squared true
active torque (for metrics) and a decimated time-major record.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.np.unsafe.ndarray import to_fixed_tuple

from cogait.control.impedance import impedance_current
from cogait.control.pd import pd_current
from cogait.devices.lokomat.profile import (
    BIN,
    D2F_H,
    D2F_K,
    DES_H,
    DES_K,
    DESD_H,
    DESD_K,
    DF_H,
    DF_K,
    F_H,
    F_K,
    FORCE_X,
    FORCE_Z,
)
from cogait.models.drive import (
    FORCE_ARM,
    INV_KM,
    KM,
    N_DRIVE_PARAMS,
    N_JOINT_FRICTION_PARAMS,
    ROTOR,
    drive_torque_split,
    joint_friction_torque,
    linkage_angle_trig,
    transmission_gain_slope_psi,
)
from cogait.models.lanes import lane, pair, splat, zip_pairs
from cogait.models.noise import normal_quad
from cogait.models.rotation import rotate_small, rotate_small_both
from cogait.models.two_link import (
    N_PARAMS,
    ankle_jacobian_trig,
    forward_dynamics_numerators,
    inverse_dynamics_constants,
    leg_constants,
)
from cogait.patient.virtual_patient import DAMPING_HIP, DAMPING_KNEE, STIFFNESS_HIP, STIFFNESS_KNEE

# controller array layout
(MODE, KP_H, KP_K, KD_H, KD_K, IMP_K_H, IMP_K_K, IMP_D_H, IMP_D_K, FORCE_KP, FORCE_KI, FEEDFORWARD,
 VEL_ALPHA) = range(13)
N_CTRL = 13
MODE_POSITION = 0.0
MODE_IMPEDANCE = 1.0

# state layout per leg
Q1, Q2, QD1, QD2, QM1_PREV, QM2_PREV, VF1, VF2, INT1, INT2, TAUM1, TAUM2, SIN1, COS1, SIN2, COS2 = range(16)
N_STATE = 16

# record columns: time, then for leg l, joint j: base 1 + 8 l + 4 j + (q, q_ref, tau_act, tau_meas)
N_RECORD_COLUMNS = 17


# contract: multiply-adds fuse (shorter chains, one rounding); arcp: a division may become a multiplication
# by a reciprocal (hoisted when the divisor is a loop constant). Neither assumes finite values, so a
# diverging leg still shows as NaN or inf; both change results in the last bits, and with them the
# machine (FMA or not) can show in the last digits of a trial's metrics.
@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract", "arcp"})
def run_stride(n, dt, n_sub, blend_n, ref_old, ref_new, table, profile, legs_true, leg_model, drives, joint_fric,
               ctrl, patient, patient_active, treadmill, noise_sigma, noise_table, noise_key, state, bins,
               counts, act_sq, record, record_every, k0):
    """Simulate one stride of ``n`` samples in place; returns the number of record rows written.

    ``profile`` (2, n, N_COLUMNS) is the stride's :mod:`profile` (nominal gait, patient's desired
    motion, treadmill force, phase bins); ``table`` (the phase table), ``patient`` and ``treadmill``
    are what it was filled from, for runners that compute per sample.
    ``state`` (2, N_STATE) is read and updated; ``bins`` (2, n_bins, 2) receives per-phase-bin sums of
    the measured drive torque and ``counts`` (2, n_bins) the samples per bin; ``act_sq`` (2, 2) the
    sum of squared true active torque; ``record`` rows every ``record_every`` global samples (k0 is
    the global index of this stride's first sample). ``noise_key`` (1,) uint64 is the trial's noise key
    (:mod:`cogait.models.noise`).
    """
    if (profile.shape[1] != n or drives.shape[1] < N_DRIVE_PARAMS or joint_fric.shape[1] < N_JOINT_FRICTION_PARAMS
            or legs_true.shape[1] < N_PARAMS or leg_model.shape[0] < N_PARAMS
            or profile[0, n - 1, BIN] >= counts.shape[1]):
        raise ValueError("run_stride: the profile must have n rows and the phase bins of counts, and the "
                         "packed drives, frictions and legs their full length")
    # the controller's mode passed as a constant: the compiler specialises the loop on it, so the per-sample
    # code has no branch left for it (the substep count stays a variable: specialising on one substep
    # gained nothing and doubled the compile time)
    position = ctrl[MODE] == MODE_POSITION
    if position:
        return _stride(True, n_sub, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives,
                       joint_fric, ctrl, patient, patient_active, noise_sigma, noise_table, noise_key, state, bins,
                       counts, act_sq, record, record_every, k0)
    return _stride(False, n_sub, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives,
                   joint_fric, ctrl, patient, patient_active, noise_sigma, noise_table, noise_key, state, bins,
                   counts, act_sq, record, record_every, k0)


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract", "arcp"})
def _stride(position, substeps, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives, joint_fric,
            ctrl, patient, patient_active, noise_sigma, noise_table, noise_key, state, bins, counts, act_sq, record,
            record_every, k0):
    """:func:`run_stride` for PD (``position`` True) or impedance control with ``substeps`` plant steps per
    sample."""
    rate = 1.0 / (n * dt)  # du/dt [1/s]
    inv_blend_n = 1.0 / blend_n
    inv_blend = 1.0 / (blend_n * dt)
    key = noise_key[0]
    da_h = ref_new[0] - ref_old[0]
    dd_h = ref_new[2] - ref_old[2]
    da_k = ref_new[3] - ref_old[3]
    dd_k = ref_new[5] - ref_old[5]
    alpha = ctrl[VEL_ALPHA]
    # constants as tuples: values in registers, not array loads repeated after every store
    consts = (rate, da_h, dd_h, da_k, dd_k, noise_sigma[0], noise_sigma[1], alpha, (1.0 - alpha) / dt, dt / substeps,
              dt, 1.0 if patient_active else 0.0)
    gains = (ctrl[KP_H], ctrl[KP_K], ctrl[KD_H], ctrl[KD_K], ctrl[IMP_K_H], ctrl[IMP_K_K], ctrl[IMP_D_H],
             ctrl[IMP_D_K], ctrl[FORCE_KP], ctrl[FORCE_KI], 1.0 if ctrl[FEEDFORWARD] != 0.0 else 0.0)
    pat = (patient[STIFFNESS_HIP], patient[STIFFNESS_KNEE], patient[DAMPING_HIP], patient[DAMPING_KNEE])
    drive_h = to_fixed_tuple(drives[0], N_DRIVE_PARAMS)
    drive_k = to_fixed_tuple(drives[1], N_DRIVE_PARAMS)
    fric_h = to_fixed_tuple(joint_fric[0], N_JOINT_FRICTION_PARAMS)
    fric_k = to_fixed_tuple(joint_fric[1], N_JOINT_FRICTION_PARAMS)
    model_lc = leg_constants(leg_model)
    legs = (to_fixed_tuple(legs_true[0], N_PARAMS), to_fixed_tuple(legs_true[1], N_PARAMS))
    plants = (leg_constants(legs[0]), leg_constants(legs[1]))
    prof_r = profile[0]
    prof_l = profile[1]
    leg = zip_pairs(legs[0], legs[1])
    plant = zip_pairs(plants[0], plants[1])
    st = zip_pairs(_load(state, 0, ref_old, prof_r, drive_h, drive_k),
                   _load(state, 1, ref_old, prof_l, drive_h, drive_k))
    act_sq_1 = splat(0.0)
    act_sq_2 = splat(0.0)
    until_record = (record_every - k0 % record_every) % record_every  # samples to the next record row
    rows = 0
    for k in range(n):
        # the reference parameters, blended over the first blend_n samples (a smoothstep in time)
        x = 1.0 if k >= blend_n else k * inv_blend_n  # exactly 1 after the blend: no stray acceleration
        blend = x * x * (3.0 - 2.0 * x)
        dblend = 6.0 * x * (1.0 - x) * inv_blend
        ddblend = (6.0 - 12.0 * x) * inv_blend * inv_blend if x < 1.0 else 0.0
        ref = (ref_old[0] + da_h * blend, ref_old[3] + da_k * blend, ref_old[2] + dd_h * blend,
               ref_old[5] + dd_k * blend, dblend, ddblend)
        st, act1, act2, qr_h, qr_k = _legs_sample(position, st, prof_r, prof_l, k, ref, consts, gains, pat, drive_h,
                                                  drive_k, fric_h, fric_k, leg, plant, model_lc, noise_table, key,
                                                  2 * (k0 + k), substeps)
        b_r = int(prof_r[k, BIN])
        b_l = int(prof_l[k, BIN])
        counts[0, b_r] += 1.0
        counts[1, b_l] += 1.0
        bins[0, b_r, 0] += lane(st[14], 0)
        bins[0, b_r, 1] += lane(st[15], 0)
        bins[1, b_l, 0] += lane(st[14], 1)
        bins[1, b_l, 1] += lane(st[15], 1)
        act_sq_1 = act_sq_1 + act1 * act1
        act_sq_2 = act_sq_2 + act2 * act2
        if until_record == 0:
            if rows < record.shape[0]:
                record[rows, 0] = (k0 + k) * dt
                for side in range(2):
                    _record_leg(record, rows, 1 + 8 * side, lane(st[8], side), lane(st[9], side), lane(qr_h, side),
                                lane(qr_k, side), lane(act1, side), lane(act2, side), lane(st[14], side),
                                lane(st[15], side))
                rows += 1
            until_record = record_every
        until_record -= 1
    for side in range(2):
        act_sq[side, 0] += lane(act_sq_1, side)
        act_sq[side, 1] += lane(act_sq_2, side)
        _store(state, side, st)
    return rows


@numba.njit(cache=True, nogil=True, inline="always")
def _column(prof_r, prof_l, k, column):
    """A profile column at sample k as a (right, left) pair."""
    return pair(prof_r[k, column], prof_l[k, column])


@numba.njit(cache=True, nogil=True, inline="always")
def _legs_sample(position, st, prof_r, prof_l, k, ref, consts, gains, pat, drive_h, drive_k, fric_h, fric_k, leg,
                 plant, model_lc, noise_table, key, counter, substeps):
    """One control sample of both legs, lane by lane (:mod:`cogait.models.lanes`): (new state tuple, true
    active torque hip, knee [N m], reference angle hip, knee [rad]), each a (right, left) pair."""
    (q1, q2, qd1, qd2, s1, c1, s2, c2, qm1_prev, qm2_prev, vf1, vf2, int1, int2, taum1, taum2,
     sr_h, cr_h, sr_k, cr_k, qr_h_prev, qr_k_prev, sp1, cp1, sp2, cp2) = st
    rate, da_h, dd_h, da_k, dd_k, sigma_q, sigma_f, alpha, beta, h, dt, active = consts
    a_h, a_k, d_h, d_k, dblend, ddblend = ref
    # reference, eq. (5), from the stride's nominal profile
    fh = _column(prof_r, prof_l, k, F_H)
    dfh = _column(prof_r, prof_l, k, DF_H)
    fk = _column(prof_r, prof_l, k, F_K)
    dfk = _column(prof_r, prof_l, k, DF_K)
    qr_h = a_h * fh + d_h
    qr_k = a_k * fk + d_k
    qdr_h = a_h * dfh * rate + (da_h * fh + dd_h) * dblend
    qdr_k = a_k * dfk * rate + (da_k * fk + dd_k) * dblend
    # sensors: potentiometer angles with noise, filtered finite-difference velocity
    rq1, rq2, rf1, rf2 = normal_quad(noise_table, key, counter)
    lq1, lq2, lf1, lf2 = normal_quad(noise_table, key, counter + 1)
    qm1 = q1 + sigma_q * pair(rq1, lq1)
    qm2 = q2 + sigma_q * pair(rq2, lq2)
    vf1 = alpha * vf1 + beta * (qm1 - qm1_prev)
    vf2 = alpha * vf2 + beta * (qm2 - qm2_prev)
    # controller -> motor current (held over the control period)
    if position:
        i_h = pd_current(qr_h, qdr_h, qm1, vf1, gains[0], gains[2])
        i_k = pd_current(qr_k, qdr_k, qm2, vf2, gains[1], gains[3])
    else:
        feedforward = gains[10]
        qddr_h = feedforward * (a_h * _column(prof_r, prof_l, k, D2F_H) * rate * rate
                                + 2.0 * da_h * dblend * dfh * rate + (da_h * fh + dd_h) * ddblend)
        qddr_k = feedforward * (a_k * _column(prof_r, prof_l, k, D2F_K) * rate * rate
                                + 2.0 * da_k * dblend * dfk * rate + (da_k * fk + dd_k) * ddblend)
        # the reference's own sine and cosine, rotated along it (a chain apart from the plant's)
        sr_h, cr_h = rotate_small(sr_h, cr_h, qr_h - qr_h_prev)
        sr_k, cr_k = rotate_small(sr_k, cr_k, qr_k - qr_k_prev)
        ff1, ff2 = inverse_dynamics_constants(sr_h, cr_k, sr_k, sr_h * cr_k - cr_h * sr_k, qdr_h, qdr_k, qddr_h,
                                              qddr_k, model_lc)
        # K_T at the measured angles: the linkage angles rotated by the sensor noise
        spm1, cpm1 = rotate_small(sp1, cp1, qm1 - q1)
        spm2, cpm2 = rotate_small(sp2, cp2, qm2 - q2)
        ktm_h, dktm_h = transmission_gain_slope_psi(cpm1, spm1, drive_h)
        ktm_k, dktm_k = transmission_gain_slope_psi(cpm2, spm2, drive_k)
        rotor_i_h = drive_h[ROTOR] * (ktm_h * qddr_h + dktm_h * vf1 * vf1) * drive_h[INV_KM]
        rotor_i_k = drive_k[ROTOR] * (ktm_k * qddr_k + dktm_k * vf2 * vf2) * drive_k[INV_KM]
        i_h, int1 = impedance_current(feedforward * ff1, qr_h, qdr_h, qm1, vf1, taum1, int1, gains[4], gains[6],
                                      gains[8], gains[9], ktm_h * drive_h[KM], rotor_i_h, dt)
        i_k, int2 = impedance_current(feedforward * ff2, qr_k, qdr_k, qm2, vf2, taum2, int2, gains[5], gains[7],
                                      gains[8], gains[9], ktm_k * drive_k[KM], rotor_i_k, dt)
    fx = _column(prof_r, prof_l, k, FORCE_X)
    fz = _column(prof_r, prof_l, k, FORCE_Z)
    des_h = _column(prof_r, prof_l, k, DES_H)
    des_k = _column(prof_r, prof_l, k, DES_K)
    desd_h = _column(prof_r, prof_l, k, DESD_H)
    desd_k = _column(prof_r, prof_l, k, DESD_K)
    act1 = splat(0.0)
    act2 = splat(0.0)
    for sub in range(substeps):
        # plant: eq. (1a) with the true orthosis + patient segments, semi-implicit Euler
        # plant: eq. (1a) with the true orthosis + patient segments, semi-implicit Euler. The step is
        # one serial chain (angle -> K_T -> drive torque -> acceleration -> angle), so each sum is
        # ordered to add its late terms last: K_T from the linkage angles carried along, the patient,
        # joint friction and treadmill first, the drive's Coulomb friction (which waits for K_T) last.
        s12 = s1 * c2 - c1 * s2
        act1 = active * (pat[0] * (des_h - q1) + pat[2] * (desd_h - qd1))
        act2 = active * (pat[1] * (des_k - q2) + pat[3] * (desd_k - qd2))
        # the treadmill's ankle force through J^T (zero in swing and when it is off)
        jx1, jx2, jz1, jz2 = ankle_jacobian_trig(c1, s1, c1 * c2 + s1 * s2, s12, leg)
        other1 = act1 - joint_friction_torque(qd1, fric_h) + jx1 * fx + jz1 * fz
        other2 = act2 - joint_friction_torque(qd2, fric_k) + jx2 * fx + jz2 * fz
        kt_h, dkt_h = transmission_gain_slope_psi(cp1, sp1, drive_h)
        kt_k, dkt_k = transmission_gain_slope_psi(cp2, sp2, drive_k)
        # eq. (1b) at the motor side, then the rotor's reflected inertia and velocity torque
        refl_h = drive_h[ROTOR] * kt_h * kt_h
        refl_k = drive_k[ROTOR] * kt_k * kt_k
        smooth1, coulomb1 = drive_torque_split(i_h, kt_h, qd1, drive_h)
        smooth2, coulomb2 = drive_torque_split(i_k, kt_k, qd2, drive_k)
        motor1 = smooth1 - drive_h[ROTOR] * kt_h * dkt_h * qd1 * qd1
        motor2 = smooth2 - drive_k[ROTOR] * kt_k * dkt_k * qd2 * qd2
        n1, n2, inv_det = forward_dynamics_numerators(s1, c2, s2, s12, qd1, qd2, (motor1 + other1) - coulomb1,
                                                      (motor2 + other2) - coulomb2, plant, refl_h, refl_k)
        qdd1 = n1 * inv_det
        qdd2 = n2 * inv_det
        if sub == 0:
            # force sensors in series with the drives (they do not see the rotor's inertia torque):
            # axial force noise through the lever arm
            taum1 = motor1 - coulomb1 - refl_h * qdd1 + sigma_f * kt_h * drive_h[FORCE_ARM] * pair(rf1, lf1)
            taum2 = motor2 - coulomb2 - refl_k * qdd2 + sigma_f * kt_k * drive_k[FORCE_ARM] * pair(rf2, lf2)
        # semi-implicit Euler, q_dot += h q_ddot and q += h q_dot, with the step folded into 1 / det M
        # (known before the numerators): each is one multiply-add after them
        h_inv_det = h * inv_det
        step1 = h * qd1 + n1 * (h * h_inv_det)
        step2 = h * qd2 + n2 * (h * h_inv_det)
        qd1 = qd1 + n1 * h_inv_det
        qd2 = qd2 + n2 * h_inv_det
        # the joint and linkage angles move by the same step: one rotation's series serves both
        s1, c1, sp1, cp1 = rotate_small_both(s1, c1, sp1, cp1, step1)
        s2, c2, sp2, cp2 = rotate_small_both(s2, c2, sp2, cp2, step2)
        q1 = q1 + step1
        q2 = q2 + step2
    new = (q1, q2, qd1, qd2, s1, c1, s2, c2, qm1, qm2, vf1, vf2, int1, int2, taum1, taum2, sr_h, cr_h, sr_k, cr_k,
           qr_h, qr_k, sp1, cp1, sp2, cp2)
    return new, act1, act2, qr_h, qr_k


@numba.njit(cache=True, nogil=True, inline="always")
def _load(state, leg, ref_old, prof, drive_h, drive_k):
    """The leg's state tuple, sines and cosines anchored exactly (the reference's at its first sample, the
    linkage angles' from the joints')."""
    st = state[leg]
    qr_h = ref_old[0] * prof[0, F_H] + ref_old[2]
    qr_k = ref_old[3] * prof[0, F_K] + ref_old[5]
    s1, c1, s2, c2 = np.sin(st[Q1]), np.cos(st[Q1]), np.sin(st[Q2]), np.cos(st[Q2])
    cp1, sp1 = linkage_angle_trig(c1, s1, drive_h)
    cp2, sp2 = linkage_angle_trig(c2, s2, drive_k)
    return (st[Q1], st[Q2], st[QD1], st[QD2], s1, c1, s2, c2, st[QM1_PREV], st[QM2_PREV], st[VF1], st[VF2],
            st[INT1], st[INT2], st[TAUM1], st[TAUM2], np.sin(qr_h), np.cos(qr_h), np.sin(qr_k), np.cos(qr_k), qr_h,
            qr_k, sp1, cp1, sp2, cp2)


@numba.njit(cache=True, nogil=True, inline="always")
def _store(state, leg, s):
    """Write lane ``leg`` of the paired state tuple back into ``state[leg]``."""
    st = state[leg]
    for i, index in enumerate((Q1, Q2, QD1, QD2, SIN1, COS1, SIN2, COS2, QM1_PREV, QM2_PREV, VF1, VF2, INT1, INT2,
                               TAUM1, TAUM2)):
        st[index] = lane(s[i], leg)


@numba.njit(cache=True, nogil=True, inline="always")
def _record_leg(record, row, base, qm1, qm2, qr_h, qr_k, act1, act2, taum1, taum2):
    record[row, base] = qm1  # measured angles
    record[row, base + 1] = qr_h
    record[row, base + 2] = act1
    record[row, base + 3] = taum1  # measured drive torques
    record[row, base + 4] = qm2
    record[row, base + 5] = qr_k
    record[row, base + 6] = act2
    record[row, base + 7] = taum2
