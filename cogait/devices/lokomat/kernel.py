"""The bilateral Lokomat closed loop at 1 kHz for one stride: a numba kernel.

Per sample and leg: reference of eq. (5) (a and d blended smoothly from the previous stride's set over
the first ``blend_n`` samples so that an update never steps the reference angle), the virtual patient's
desired motion and active torque, sensors with noise, PD (eq. 2) or impedance (eq. 17) control, the
drive of eq. (1b) with its reflected rotor inertia, joint friction, optional treadmill torque, and the
true orthosis + patient dynamics of eq. (1a), integrated by semi-implicit Euler with ``n_sub``
substeps per control sample. Each angle's sine and cosine are carried along and rotated by each step's
small increment
(:mod:`cogait.models.rotation`), re-anchored exactly at the stride start; the controller's angles
(measured, reference) are reached from them the same way.

Time on the grid is t_k = k dt from the right heel strike; the right leg's phase is u = k / n and the
left leg's u + 0.5 (mod 1). Outputs are per-phase-bin sums of the measured drive torque in each leg's
own phase (for estimation and adaptation), the sum of squared true active torque (for metrics) and a
decimated time-major record.
"""

from __future__ import annotations

import numba
import numpy as np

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
    ROTOR,
    drive_torque_gain,
    joint_friction_torque,
    transmission_gain_slope_trig,
)
from cogait.models.noise import normal_quad
from cogait.models.rotation import rotate
from cogait.models.two_link import ankle_jacobian_trig, forward_dynamics_trig, inverse_dynamics_trig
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


# contract: multiply-adds fuse (shorter chains, one rounding); arcp: divisions by a loop constant become
# multiplications. Neither assumes finite values, so a diverging leg still shows as NaN or inf.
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
    the global index of this stride's first sample).
    """
    rate = 1.0 / (n * dt)  # du/dt [1/s]
    h = dt / n_sub
    inv_blend = 1.0 / (blend_n * dt)
    sigma_q = noise_sigma[0]
    sigma_f = noise_sigma[1]
    key = noise_key[0]
    alpha = ctrl[VEL_ALPHA]
    beta = (1.0 - alpha) / dt  # first-order low-pass of the finite-difference velocity
    position_mode = ctrl[MODE] == MODE_POSITION
    treadmill_on = treadmill[0] != 0.0
    drive_h = drives[0]
    drive_k = drives[1]
    fric_h = joint_fric[0]
    fric_k = joint_fric[1]
    lead_h = drive_h[FORCE_ARM]
    lead_k = drive_k[FORCE_ARM]
    km_h = drive_h[KM]
    km_k = drive_k[KM]
    inv_km_h = drive_h[INV_KM]
    inv_km_k = drive_k[INV_KM]
    rotor_h = drive_h[ROTOR]
    rotor_k = drive_k[ROTOR]
    da_h = ref_new[0] - ref_old[0]
    dd_h = ref_new[2] - ref_old[2]
    da_k = ref_new[3] - ref_old[3]
    dd_k = ref_new[5] - ref_old[5]
    kp_h = ctrl[KP_H]
    kp_k = ctrl[KP_K]
    kd_h = ctrl[KD_H]
    kd_k = ctrl[KD_K]
    imp_k_h = ctrl[IMP_K_H]
    imp_k_k = ctrl[IMP_K_K]
    imp_d_h = ctrl[IMP_D_H]
    imp_d_k = ctrl[IMP_D_K]
    force_kp = ctrl[FORCE_KP]
    force_ki = ctrl[FORCE_KI]
    feedforward = ctrl[FEEDFORWARD] != 0.0
    k_pat_h = patient[STIFFNESS_HIP]
    k_pat_k = patient[STIFFNESS_KNEE]
    d_pat_h = patient[DAMPING_HIP]
    d_pat_k = patient[DAMPING_KNEE]
    inv_blend_n = 1.0 / blend_n
    first_record = (record_every - k0 % record_every) % record_every  # first sample with a record row
    rows = 0
    # The legs are independent systems that share the reference parameters: each leg runs the whole
    # stride with its state in local variables (registers), then the next.
    for leg in range(2):
        lp = legs_true[leg]
        st = state[leg]
        q1 = st[Q1]
        q2 = st[Q2]
        qd1 = st[QD1]
        qd2 = st[QD2]
        qm1_prev = st[QM1_PREV]
        qm2_prev = st[QM2_PREV]
        vf1 = st[VF1]
        vf2 = st[VF2]
        int1 = st[INT1]
        int2 = st[INT2]
        taum1 = st[TAUM1]
        taum2 = st[TAUM2]
        s1 = np.sin(q1)
        c1 = np.cos(q1)
        s2 = np.sin(q2)
        c2 = np.cos(q2)
        until_record = first_record
        rows = 0
        prof = profile[leg]
        sr_h = cr_h = sr_k = cr_k = qr_h_prev = qr_k_prev = 0.0
        for k in range(n):
            x = 1.0 if k >= blend_n else k * inv_blend_n
            blend = x * x * (3.0 - 2.0 * x)
            dblend = 6.0 * x * (1.0 - x) * inv_blend
            a_h = ref_old[0] + da_h * blend
            a_k = ref_old[3] + da_k * blend
            d_h = ref_old[2] + dd_h * blend
            d_k = ref_old[5] + dd_k * blend
            b = int(prof[k, BIN])
            # reference, eq. (5), with the parameters blended over the first samples of the stride
            fh = prof[k, F_H]
            dfh = prof[k, DF_H]
            fk = prof[k, F_K]
            dfk = prof[k, DF_K]
            qr_h = a_h * fh + d_h
            qr_k = a_k * fk + d_k
            qdr_h = a_h * dfh * rate + (da_h * fh + dd_h) * dblend
            qdr_k = a_k * dfk * rate + (da_k * fk + dd_k) * dblend
            # sensors: potentiometer angles with noise, filtered finite-difference velocity
            nq1, nq2, nf1, nf2 = normal_quad(noise_table, key, 2 * (k0 + k) + leg)
            qm1 = q1 + sigma_q * nq1
            qm2 = q2 + sigma_q * nq2
            vf1 = alpha * vf1 + beta * (qm1 - qm1_prev)
            vf2 = alpha * vf2 + beta * (qm2 - qm2_prev)
            qm1_prev = qm1
            qm2_prev = qm2
            # controller -> motor current (held over the control period)
            if position_mode:
                i_h = pd_current(qr_h, qdr_h, qm1, vf1, kp_h, kd_h)
                i_k = pd_current(qr_k, qdr_k, qm2, vf2, kp_k, kd_k)
            else:
                ff1 = 0.0
                ff2 = 0.0
                qddr_h = 0.0
                qddr_k = 0.0
                if feedforward:
                    ddblend = (6.0 - 12.0 * x) * inv_blend * inv_blend if x < 1.0 else 0.0
                    qddr_h = (a_h * prof[k, D2F_H] * rate * rate + 2.0 * da_h * dblend * dfh * rate
                              + (da_h * fh + dd_h) * ddblend)
                    qddr_k = (a_k * prof[k, D2F_K] * rate * rate + 2.0 * da_k * dblend * dfk * rate
                              + (da_k * fk + dd_k) * ddblend)
                    # the reference's own sine and cosine, rotated along it (a chain apart from the plant's)
                    if k == 0:
                        sr_h, cr_h, sr_k, cr_k = np.sin(qr_h), np.cos(qr_h), np.sin(qr_k), np.cos(qr_k)
                    else:
                        sr_h, cr_h = rotate(sr_h, cr_h, qr_h_prev, qr_h - qr_h_prev)
                        sr_k, cr_k = rotate(sr_k, cr_k, qr_k_prev, qr_k - qr_k_prev)
                    qr_h_prev = qr_h
                    qr_k_prev = qr_k
                    ff1, ff2 = inverse_dynamics_trig(sr_h, cr_k, sr_k, sr_h * cr_k - cr_h * sr_k, qdr_h, qdr_k,
                                                     qddr_h, qddr_k, leg_model)
                sm1, cm1 = rotate(s1, c1, q1, qm1 - q1)
                sm2, cm2 = rotate(s2, c2, q2, qm2 - q2)
                ktm_h, dktm_h = transmission_gain_slope_trig(cm1, sm1, drive_h)
                ktm_k, dktm_k = transmission_gain_slope_trig(cm2, sm2, drive_k)
                rotor_i_h = rotor_h * (ktm_h * qddr_h + dktm_h * vf1 * vf1) * inv_km_h
                rotor_i_k = rotor_k * (ktm_k * qddr_k + dktm_k * vf2 * vf2) * inv_km_k
                i_h, int1 = impedance_current(ff1, qr_h, qdr_h, qm1, vf1, taum1, int1, imp_k_h, imp_d_h,
                                              force_kp, force_ki, ktm_h * km_h, rotor_i_h, dt)
                i_k, int2 = impedance_current(ff2, qr_k, qdr_k, qm2, vf2, taum2, int2, imp_k_k, imp_d_k,
                                              force_kp, force_ki, ktm_k * km_k, rotor_i_k, dt)
            fx = prof[k, FORCE_X]
            fz = prof[k, FORCE_Z]
            act1 = 0.0
            act2 = 0.0
            for sub in range(n_sub):
                # plant: eq. (1a) with the true orthosis + patient segments, semi-implicit Euler
                s12 = s1 * c2 - c1 * s2
                kt_h, dkt_h = transmission_gain_slope_trig(c1, s1, drive_h)
                kt_k, dkt_k = transmission_gain_slope_trig(c2, s2, drive_k)
                # eq. (1b) at the motor side, then the rotor's reflected inertia and velocity torque
                refl_h = rotor_h * kt_h * kt_h
                refl_k = rotor_k * kt_k * kt_k
                vel_h = rotor_h * kt_h * dkt_h * qd1 * qd1
                vel_k = rotor_k * kt_k * dkt_k * qd2 * qd2
                tau_motor1 = drive_torque_gain(i_h, kt_h, qd1, drive_h) - vel_h
                tau_motor2 = drive_torque_gain(i_k, kt_k, qd2, drive_k) - vel_k
                if patient_active:
                    act1 = k_pat_h * (prof[k, DES_H] - q1) + d_pat_h * (prof[k, DESD_H] - qd1)
                    act2 = k_pat_k * (prof[k, DES_K] - q2) + d_pat_k * (prof[k, DESD_K] - qd2)
                tau1 = tau_motor1 + act1 - joint_friction_torque(qd1, fric_h)
                tau2 = tau_motor2 + act2 - joint_friction_torque(qd2, fric_k)
                if treadmill_on:
                    jx1, jx2, jz1, jz2 = ankle_jacobian_trig(c1, s1, c1 * c2 + s1 * s2, s12, lp)
                    tau1 += jx1 * fx + jz1 * fz
                    tau2 += jx2 * fx + jz2 * fz
                qdd1, qdd2 = forward_dynamics_trig(s1, c2, s2, s12, qd1, qd2, tau1, tau2, lp, refl_h, refl_k)
                tau_bs1 = tau_motor1 - refl_h * qdd1  # what the force sensor in series sees
                tau_bs2 = tau_motor2 - refl_k * qdd2
                qd1 = qd1 + h * qdd1
                qd2 = qd2 + h * qdd2
                s1, c1 = rotate(s1, c1, q1, h * qd1)
                s2, c2 = rotate(s2, c2, q2, h * qd2)
                q1 = q1 + h * qd1
                q2 = q2 + h * qd2
                if sub == 0:
                    # force sensors in series with the drives: axial force noise through the lever arm
                    taum1 = tau_bs1 + sigma_f * kt_h * lead_h * nf1
                    taum2 = tau_bs2 + sigma_f * kt_k * lead_k * nf2
            counts[leg, b] += 1.0
            bins[leg, b, 0] += taum1
            bins[leg, b, 1] += taum2
            act_sq[leg, 0] += act1 * act1
            act_sq[leg, 1] += act2 * act2
            if until_record == 0 and rows < record.shape[0]:
                base = 1 + 8 * leg
                record[rows, 0] = (k0 + k) * dt
                record[rows, base] = qm1
                record[rows, base + 1] = qr_h
                record[rows, base + 2] = act1
                record[rows, base + 3] = taum1
                record[rows, base + 4] = qm2
                record[rows, base + 5] = qr_k
                record[rows, base + 6] = act2
                record[rows, base + 7] = taum2
                rows += 1
            until_record = record_every - 1 if until_record == 0 else until_record - 1
        st[Q1] = q1
        st[Q2] = q2
        st[QD1] = qd1
        st[QD2] = qd2
        st[QM1_PREV] = qm1_prev
        st[QM2_PREV] = qm2_prev
        st[VF1] = vf1
        st[VF2] = vf2
        st[INT1] = int1
        st[INT2] = int2
        st[TAUM1] = taum1
        st[TAUM2] = taum2
        st[SIN1] = s1
        st[COS1] = c1
        st[SIN2] = s2
        st[COS2] = c2
    return rows
