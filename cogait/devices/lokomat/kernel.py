"""The bilateral Lokomat closed loop at 1 kHz for one stride: a numba kernel.

Per sample and leg: reference of eq. (5) (a and d blended smoothly from the previous stride's set over
the first ``blend_n`` samples so that an update never steps the reference angle), the virtual patient's
desired motion and active torque, sensors with noise, PD (eq. 2) or impedance (eq. 17) control, the
drive of eq. (1b) with its reflected rotor inertia, joint friction, optional treadmill torque, and the
true orthosis + patient dynamics of eq. (1a), integrated by semi-implicit Euler with ``n_sub``
substeps per control sample.

Built for the CPU's parallelism: the two legs are independent chains (angle -> drive torque ->
acceleration -> angle), so each sample steps both legs in one straight block of code without branches
(the controller's mode and a single substep reach :func:`_stride` as constants; the treadmill and
the patient's onset act through factors), which lets the compiler interleave them. Each angle's sine and
cosine are carried along and rotated by each step's small increment (:mod:`cogait.models.rotation`),
re-anchored exactly at the stride start; so are the reference's, for the feedforward torque.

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
    drive_torque_gain,
    joint_friction_torque,
    transmission_gain_slope_trig,
)
from cogait.models.noise import normal_quad
from cogait.models.rotation import rotate_small
from cogait.models.two_link import (
    N_PARAMS,
    ankle_jacobian_trig,
    forward_dynamics_constants,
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
    # the controller's mode and a single substep passed as constants: the compiler specialises the loop on
    # them, so the per-sample code has no branch left for either
    position = ctrl[MODE] == MODE_POSITION
    if position and n_sub == 1:
        return _stride(True, 1, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives, joint_fric,
                       ctrl, patient, patient_active, noise_sigma, noise_table, noise_key, state, bins, counts,
                       act_sq, record, record_every, k0)
    if position:
        return _stride(True, n_sub, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives,
                       joint_fric, ctrl, patient, patient_active, noise_sigma, noise_table, noise_key, state, bins,
                       counts, act_sq, record, record_every, k0)
    if n_sub == 1:
        return _stride(False, 1, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives,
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
    right = _load(state, 0, ref_old, prof_r)
    left = _load(state, 1, ref_old, prof_l)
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
        counter = 2 * (k0 + k)
        right, act_r1, act_r2, qr_r1, qr_r2 = _leg_sample(position, right, prof_r, k, ref, consts, gains, pat,
                                                         drive_h, drive_k, fric_h, fric_k, legs[0], plants[0],
                                                         model_lc, noise_table, key, counter, substeps)
        left, act_l1, act_l2, qr_l1, qr_l2 = _leg_sample(position, left, prof_l, k, ref, consts, gains, pat,
                                                        drive_h, drive_k, fric_h, fric_k, legs[1], plants[1],
                                                        model_lc, noise_table, key, counter + 1, substeps)
        b_r = int(prof_r[k, BIN])
        b_l = int(prof_l[k, BIN])
        counts[0, b_r] += 1.0
        counts[1, b_l] += 1.0
        bins[0, b_r, 0] += right[14]
        bins[0, b_r, 1] += right[15]
        bins[1, b_l, 0] += left[14]
        bins[1, b_l, 1] += left[15]
        act_sq[0, 0] += act_r1 * act_r1
        act_sq[0, 1] += act_r2 * act_r2
        act_sq[1, 0] += act_l1 * act_l1
        act_sq[1, 1] += act_l2 * act_l2
        if until_record == 0:
            if rows < record.shape[0]:
                record[rows, 0] = (k0 + k) * dt
                _record_leg(record, rows, 1, right, qr_r1, qr_r2, act_r1, act_r2)
                _record_leg(record, rows, 9, left, qr_l1, qr_l2, act_l1, act_l2)
                rows += 1
            until_record = record_every
        until_record -= 1
    _store(state, 0, right)
    _store(state, 1, left)
    return rows


@numba.njit(cache=True, nogil=True, inline="always")
def _leg_sample(position, st, prof, k, ref, consts, gains, pat, drive_h, drive_k, fric_h, fric_k, lp, lc, model_lc,
                noise_table, key, counter, substeps):
    """One control sample of one leg: (new state tuple, true active torque hip, knee [N m], reference
    angle hip, knee [rad])."""
    (q1, q2, qd1, qd2, s1, c1, s2, c2, qm1_prev, qm2_prev, vf1, vf2, int1, int2, taum1, taum2,
     sr_h, cr_h, sr_k, cr_k, qr_h_prev, qr_k_prev) = st
    rate, da_h, dd_h, da_k, dd_k, sigma_q, sigma_f, alpha, beta, h, dt, active = consts
    a_h, a_k, d_h, d_k, dblend, ddblend = ref
    # reference, eq. (5), from the stride's nominal profile
    fh = prof[k, F_H]
    dfh = prof[k, DF_H]
    fk = prof[k, F_K]
    dfk = prof[k, DF_K]
    qr_h = a_h * fh + d_h
    qr_k = a_k * fk + d_k
    qdr_h = a_h * dfh * rate + (da_h * fh + dd_h) * dblend
    qdr_k = a_k * dfk * rate + (da_k * fk + dd_k) * dblend
    # sensors: potentiometer angles with noise, filtered finite-difference velocity
    nq1, nq2, nf1, nf2 = normal_quad(noise_table, key, counter)
    qm1 = q1 + sigma_q * nq1
    qm2 = q2 + sigma_q * nq2
    vf1 = alpha * vf1 + beta * (qm1 - qm1_prev)
    vf2 = alpha * vf2 + beta * (qm2 - qm2_prev)
    # controller -> motor current (held over the control period)
    if position:
        i_h = pd_current(qr_h, qdr_h, qm1, vf1, gains[0], gains[2])
        i_k = pd_current(qr_k, qdr_k, qm2, vf2, gains[1], gains[3])
    else:
        feedforward = gains[10]
        qddr_h = feedforward * (a_h * prof[k, D2F_H] * rate * rate + 2.0 * da_h * dblend * dfh * rate
                                + (da_h * fh + dd_h) * ddblend)
        qddr_k = feedforward * (a_k * prof[k, D2F_K] * rate * rate + 2.0 * da_k * dblend * dfk * rate
                                + (da_k * fk + dd_k) * ddblend)
        # the reference's own sine and cosine, rotated along it (a chain apart from the plant's)
        sr_h, cr_h = rotate_small(sr_h, cr_h, qr_h - qr_h_prev)
        sr_k, cr_k = rotate_small(sr_k, cr_k, qr_k - qr_k_prev)
        ff1, ff2 = inverse_dynamics_constants(sr_h, cr_k, sr_k, sr_h * cr_k - cr_h * sr_k, qdr_h, qdr_k, qddr_h,
                                              qddr_k, model_lc)
        sm1, cm1 = rotate_small(s1, c1, qm1 - q1)
        sm2, cm2 = rotate_small(s2, c2, qm2 - q2)
        ktm_h, dktm_h = transmission_gain_slope_trig(cm1, sm1, drive_h)
        ktm_k, dktm_k = transmission_gain_slope_trig(cm2, sm2, drive_k)
        rotor_i_h = drive_h[ROTOR] * (ktm_h * qddr_h + dktm_h * vf1 * vf1) * drive_h[INV_KM]
        rotor_i_k = drive_k[ROTOR] * (ktm_k * qddr_k + dktm_k * vf2 * vf2) * drive_k[INV_KM]
        i_h, int1 = impedance_current(feedforward * ff1, qr_h, qdr_h, qm1, vf1, taum1, int1, gains[4], gains[6],
                                      gains[8], gains[9], ktm_h * drive_h[KM], rotor_i_h, dt)
        i_k, int2 = impedance_current(feedforward * ff2, qr_k, qdr_k, qm2, vf2, taum2, int2, gains[5], gains[7],
                                      gains[8], gains[9], ktm_k * drive_k[KM], rotor_i_k, dt)
    fx = prof[k, FORCE_X]
    fz = prof[k, FORCE_Z]
    act1 = 0.0
    act2 = 0.0
    for sub in range(substeps):
        # plant: eq. (1a) with the true orthosis + patient segments, semi-implicit Euler
        s12 = s1 * c2 - c1 * s2
        kt_h, dkt_h = transmission_gain_slope_trig(c1, s1, drive_h)
        kt_k, dkt_k = transmission_gain_slope_trig(c2, s2, drive_k)
        # eq. (1b) at the motor side, then the rotor's reflected inertia and velocity torque
        refl_h = drive_h[ROTOR] * kt_h * kt_h
        refl_k = drive_k[ROTOR] * kt_k * kt_k
        tau_motor1 = drive_torque_gain(i_h, kt_h, qd1, drive_h) - drive_h[ROTOR] * kt_h * dkt_h * qd1 * qd1
        tau_motor2 = drive_torque_gain(i_k, kt_k, qd2, drive_k) - drive_k[ROTOR] * kt_k * dkt_k * qd2 * qd2
        act1 = active * (pat[0] * (prof[k, DES_H] - q1) + pat[2] * (prof[k, DESD_H] - qd1))
        act2 = active * (pat[1] * (prof[k, DES_K] - q2) + pat[3] * (prof[k, DESD_K] - qd2))
        # the treadmill's ankle force through J^T (zero in swing and when it is off)
        jx1, jx2, jz1, jz2 = ankle_jacobian_trig(c1, s1, c1 * c2 + s1 * s2, s12, lp)
        tau1 = tau_motor1 + act1 - joint_friction_torque(qd1, fric_h) + jx1 * fx + jz1 * fz
        tau2 = tau_motor2 + act2 - joint_friction_torque(qd2, fric_k) + jx2 * fx + jz2 * fz
        qdd1, qdd2 = forward_dynamics_constants(s1, c2, s2, s12, qd1, qd2, tau1, tau2, lc, refl_h, refl_k)
        if sub == 0:
            # force sensors in series with the drives (they do not see the rotor's inertia torque):
            # axial force noise through the lever arm
            taum1 = tau_motor1 - refl_h * qdd1 + sigma_f * kt_h * drive_h[FORCE_ARM] * nf1
            taum2 = tau_motor2 - refl_k * qdd2 + sigma_f * kt_k * drive_k[FORCE_ARM] * nf2
        qd1 = qd1 + h * qdd1
        qd2 = qd2 + h * qdd2
        s1, c1 = rotate_small(s1, c1, h * qd1)
        s2, c2 = rotate_small(s2, c2, h * qd2)
        q1 = q1 + h * qd1
        q2 = q2 + h * qd2
    new = (q1, q2, qd1, qd2, s1, c1, s2, c2, qm1, qm2, vf1, vf2, int1, int2, taum1, taum2, sr_h, cr_h, sr_k, cr_k,
           qr_h, qr_k)
    return new, act1, act2, qr_h, qr_k


@numba.njit(cache=True, nogil=True, inline="always")
def _load(state, leg, ref_old, prof):
    """The leg's state tuple, sines and cosines anchored exactly (the reference's at its first sample)."""
    st = state[leg]
    qr_h = ref_old[0] * prof[0, F_H] + ref_old[2]
    qr_k = ref_old[3] * prof[0, F_K] + ref_old[5]
    return (st[Q1], st[Q2], st[QD1], st[QD2], np.sin(st[Q1]), np.cos(st[Q1]), np.sin(st[Q2]), np.cos(st[Q2]),
            st[QM1_PREV], st[QM2_PREV], st[VF1], st[VF2], st[INT1], st[INT2], st[TAUM1], st[TAUM2],
            np.sin(qr_h), np.cos(qr_h), np.sin(qr_k), np.cos(qr_k), qr_h, qr_k)


@numba.njit(cache=True, nogil=True, inline="always")
def _store(state, leg, s):
    st = state[leg]
    st[Q1] = s[0]
    st[Q2] = s[1]
    st[QD1] = s[2]
    st[QD2] = s[3]
    st[SIN1] = s[4]
    st[COS1] = s[5]
    st[SIN2] = s[6]
    st[COS2] = s[7]
    st[QM1_PREV] = s[8]
    st[QM2_PREV] = s[9]
    st[VF1] = s[10]
    st[VF2] = s[11]
    st[INT1] = s[12]
    st[INT2] = s[13]
    st[TAUM1] = s[14]
    st[TAUM2] = s[15]


@numba.njit(cache=True, nogil=True, inline="always")
def _record_leg(record, row, base, s, qr_h, qr_k, act1, act2):
    record[row, base] = s[8]  # measured angles
    record[row, base + 1] = qr_h
    record[row, base + 2] = act1
    record[row, base + 3] = s[14]  # measured drive torques
    record[row, base + 4] = s[9]
    record[row, base + 5] = qr_k
    record[row, base + 6] = act2
    record[row, base + 7] = s[15]
