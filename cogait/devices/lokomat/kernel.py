"""The bilateral Lokomat closed loop at 1 kHz for one stride: a numba kernel.

Per sample and leg: reference of eq. (5) (parameters blended smoothly from the previous stride's set
over the first ``blend_n`` samples so that an update never steps the reference), the virtual patient's
desired motion and active torque, sensors with noise, PD (eq. 2) or impedance (eq. 17) control, the
drive of eq. (1b), joint friction, optional treadmill torque, and the true orthosis + patient dynamics
of eq. (1a), integrated by semi-implicit Euler with ``n_sub`` substeps per control sample. Each
angle's sine and cosine are carried in the state and rotated by each step's small increment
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
from cogait.gait.phase_table import interpolate
from cogait.models.drive import (
    KM,
    LEAD,
    drive_torque_gain,
    joint_friction_torque,
    transmission_gain_trig,
)
from cogait.models.noise import standard_normal
from cogait.models.rotation import rotate
from cogait.models.two_link import ankle_jacobian, forward_dynamics_trig, inverse_dynamics_trig
from cogait.patient.treadmill import ground_force
from cogait.patient.virtual_patient import (
    DAMPING_HIP,
    DAMPING_KNEE,
    PREFERRED_STRIDE,
    STIFFNESS_HIP,
    STIFFNESS_KNEE,
    desired_motion,
)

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


@numba.njit(cache=True, nogil=True, error_model="numpy")
def run_stride(n, dt, n_sub, blend_n, ref_old, ref_new, table, legs_true, leg_model, drives, joint_fric,
               ctrl, patient, patient_active, treadmill, noise_sigma, noise_table, rng_state, state, bins,
               counts, act_sq, record, record_every, k0):
    """Simulate one stride of ``n`` samples in place; returns the number of record rows written.

    ``table`` is the nominal gait's phase table of :mod:`.phase_tables`.
    ``state`` (2, N_STATE) is read and updated; ``bins`` (2, n_bins, 2) receives per-phase-bin sums of
    the measured drive torque and ``counts`` (2, n_bins) the samples per bin; ``act_sq`` (2, 2) the
    sum of squared true active torque; ``record`` rows every ``record_every`` global samples (k0 is
    the global index of this stride's first sample).
    """
    n_bins = counts.shape[1]
    rate = 1.0 / (n * dt)  # du/dt [1/s]
    h = dt / n_sub
    inv_blend = 1.0 / (blend_n * dt)
    ratio = n * dt / patient[PREFERRED_STRIDE]  # robot stride / patient's preferred stride duration
    sigma_q = noise_sigma[0]
    sigma_f = noise_sigma[1]
    alpha = ctrl[VEL_ALPHA]
    beta = (1.0 - alpha) / dt  # first-order low-pass of the finite-difference velocity
    position_mode = ctrl[MODE] == MODE_POSITION
    treadmill_on = treadmill[0] != 0.0
    lead_h = drives[0][LEAD] / (2.0 * np.pi)
    lead_k = drives[1][LEAD] / (2.0 * np.pi)
    km_h = drives[0][KM]
    km_k = drives[1][KM]
    da_h = ref_new[0] - ref_old[0]
    dd_h = ref_new[2] - ref_old[2]
    da_k = ref_new[3] - ref_old[3]
    dd_k = ref_new[5] - ref_old[5]
    rows = 0
    for leg in range(2):
        st = state[leg]
        st[SIN1] = np.sin(st[Q1])
        st[COS1] = np.cos(st[Q1])
        st[SIN2] = np.sin(st[Q2])
        st[COS2] = np.cos(st[Q2])
    inv_n = 1.0 / n
    inv_blend_n = 1.0 / blend_n
    until_record = (record_every - k0 % record_every) % record_every  # samples to the next record row
    for k in range(n):
        s = k * inv_n
        x = min(k * inv_blend_n, 1.0)
        blend = x * x * (3.0 - 2.0 * x)
        dblend = 6.0 * x * (1.0 - x) * inv_blend
        ddblend = (6.0 - 12.0 * x) * inv_blend * inv_blend if x < 1.0 else 0.0
        a_h = ref_old[0] + da_h * blend
        a_k = ref_old[3] + da_k * blend
        d_h = ref_old[2] + dd_h * blend
        d_k = ref_old[5] + dd_k * blend
        do_record = until_record == 0 and rows < record.shape[0]
        until_record = record_every - 1 if until_record == 0 else until_record - 1
        if do_record:
            record[rows, 0] = (k0 + k) * dt
        for leg in range(2):
            u = s + 0.5 * leg
            if u >= 1.0:
                u -= 1.0
            b = min(int(u * n_bins), n_bins - 1)
            lp = legs_true[leg]
            st = state[leg]
            # reference, eq. (5), with the parameters blended over the first samples of the stride
            i, w = interpolate(table, u)
            fh = table[i, 0] + w * (table[i + 1, 0] - table[i, 0])
            dfh = table[i, 1] + w * (table[i + 1, 1] - table[i, 1])
            d2fh = table[i, 2] + w * (table[i + 1, 2] - table[i, 2])
            fk = table[i, 3] + w * (table[i + 1, 3] - table[i, 3])
            dfk = table[i, 4] + w * (table[i + 1, 4] - table[i, 4])
            d2fk = table[i, 5] + w * (table[i + 1, 5] - table[i, 5])
            qr_h = a_h * fh + d_h
            qr_k = a_k * fk + d_k
            qdr_h = a_h * dfh * rate + (da_h * fh + dd_h) * dblend
            qdr_k = a_k * dfk * rate + (da_k * fk + dd_k) * dblend
            # the patient's desired motion, re-synchronised at heel strike
            qdes_h, qdes_k, qdotdes_h, qdotdes_k = desired_motion(u, rate, ratio, table, patient)
            # sensors: potentiometer angles with noise, filtered finite-difference velocity
            qm1 = st[Q1] + sigma_q * standard_normal(noise_table, rng_state)
            qm2 = st[Q2] + sigma_q * standard_normal(noise_table, rng_state)
            st[VF1] = alpha * st[VF1] + beta * (qm1 - st[QM1_PREV])
            st[VF2] = alpha * st[VF2] + beta * (qm2 - st[QM2_PREV])
            st[QM1_PREV] = qm1
            st[QM2_PREV] = qm2
            # controller -> motor current (held over the control period)
            if position_mode:
                i_h = pd_current(qr_h, qdr_h, qm1, st[VF1], ctrl[KP_H], ctrl[KD_H])
                i_k = pd_current(qr_k, qdr_k, qm2, st[VF2], ctrl[KP_K], ctrl[KD_K])
            else:
                ff1 = 0.0
                ff2 = 0.0
                if ctrl[FEEDFORWARD] != 0.0:
                    qddr_h = a_h * d2fh * rate * rate + 2.0 * da_h * dblend * dfh * rate + (da_h * fh + dd_h) * ddblend
                    qddr_k = a_k * d2fk * rate * rate + 2.0 * da_k * dblend * dfk * rate + (da_k * fk + dd_k) * ddblend
                    sr1, cr1 = rotate(st[SIN1], st[COS1], st[Q1], qr_h - st[Q1])
                    sr2, cr2 = rotate(st[SIN2], st[COS2], st[Q2], qr_k - st[Q2])
                    ff1, ff2 = inverse_dynamics_trig(sr1, cr2, sr2, sr1 * cr2 - cr1 * sr2, qdr_h, qdr_k, qddr_h,
                                                     qddr_k, leg_model)
                sm1, cm1 = rotate(st[SIN1], st[COS1], st[Q1], qm1 - st[Q1])
                sm2, cm2 = rotate(st[SIN2], st[COS2], st[Q2], qm2 - st[Q2])
                tpa1 = transmission_gain_trig(cm1, sm1, drives[0]) * km_h
                tpa2 = transmission_gain_trig(cm2, sm2, drives[1]) * km_k
                i_h, st[INT1] = impedance_current(ff1, qr_h, qdr_h, qm1, st[VF1], st[TAUM1], st[INT1],
                                                  ctrl[IMP_K_H], ctrl[IMP_D_H], ctrl[FORCE_KP], ctrl[FORCE_KI],
                                                  tpa1, dt)
                i_k, st[INT2] = impedance_current(ff2, qr_k, qdr_k, qm2, st[VF2], st[TAUM2], st[INT2],
                                                  ctrl[IMP_K_K], ctrl[IMP_D_K], ctrl[FORCE_KP], ctrl[FORCE_KI],
                                                  tpa2, dt)
            fx, fz = ground_force(u, treadmill)
            act1 = 0.0
            act2 = 0.0
            for sub in range(n_sub):
                # plant: eq. (1a) with the true orthosis + patient segments, semi-implicit Euler
                q1 = st[Q1]
                q2 = st[Q2]
                qd1 = st[QD1]
                qd2 = st[QD2]
                s1 = st[SIN1]
                c1 = st[COS1]
                s2 = st[SIN2]
                c2 = st[COS2]
                s12 = s1 * c2 - c1 * s2
                kt_h = transmission_gain_trig(c1, s1, drives[0])
                kt_k = transmission_gain_trig(c2, s2, drives[1])
                tau_bs1 = drive_torque_gain(i_h, kt_h, qd1, drives[0])
                tau_bs2 = drive_torque_gain(i_k, kt_k, qd2, drives[1])
                if patient_active:
                    act1 = patient[STIFFNESS_HIP] * (qdes_h - q1) + patient[DAMPING_HIP] * (qdotdes_h - qd1)
                    act2 = patient[STIFFNESS_KNEE] * (qdes_k - q2) + patient[DAMPING_KNEE] * (qdotdes_k - qd2)
                tau1 = tau_bs1 + act1 - joint_friction_torque(qd1, joint_fric[0])
                tau2 = tau_bs2 + act2 - joint_friction_torque(qd2, joint_fric[1])
                if treadmill_on:
                    jx1, jx2, jz1, jz2 = ankle_jacobian(q1, q2, lp)
                    tau1 += jx1 * fx + jz1 * fz
                    tau2 += jx2 * fx + jz2 * fz
                qdd1, qdd2 = forward_dynamics_trig(s1, c2, s2, s12, qd1, qd2, tau1, tau2, lp)
                st[QD1] = qd1 + h * qdd1
                st[QD2] = qd2 + h * qdd2
                st[Q1] = q1 + h * st[QD1]
                st[Q2] = q2 + h * st[QD2]
                st[SIN1], st[COS1] = rotate(s1, c1, q1, h * st[QD1])
                st[SIN2], st[COS2] = rotate(s2, c2, q2, h * st[QD2])
                if sub == 0:
                    # force sensors in series with the drives: axial force noise through the lever arm
                    st[TAUM1] = tau_bs1 + sigma_f * kt_h * lead_h * standard_normal(noise_table, rng_state)
                    st[TAUM2] = tau_bs2 + sigma_f * kt_k * lead_k * standard_normal(noise_table, rng_state)
            counts[leg, b] += 1.0
            bins[leg, b, 0] += st[TAUM1]
            bins[leg, b, 1] += st[TAUM2]
            act_sq[leg, 0] += act1 * act1
            act_sq[leg, 1] += act2 * act2
            if do_record:
                base = 1 + 8 * leg
                record[rows, base] = qm1
                record[rows, base + 1] = qr_h
                record[rows, base + 2] = act1
                record[rows, base + 3] = st[TAUM1]
                record[rows, base + 4] = qm2
                record[rows, base + 5] = qr_k
                record[rows, base + 6] = act2
                record[rows, base + 7] = st[TAUM2]
        if do_record:
            rows += 1
    return rows
