"""The bilateral Lokomat closed loop at 1 kHz for one stride: a numba kernel.

Per sample and leg: reference of eq. (5) (parameters blended smoothly from the previous stride's set
over the first ``blend_n`` samples so that an update never steps the reference), the virtual patient's
desired motion and active torque, sensors with noise, PD (eq. 2) or impedance (eq. 17) control, the
drive of eq. (1b), joint friction, optional treadmill torque, and the true orthosis + patient dynamics
of eq. (1a), integrated by semi-implicit Euler with ``n_sub`` substeps per control sample.

Time on the grid is t_k = k dt from the right heel strike; the right leg's phase is u = k / n and the
left leg's u + 0.5 (mod 1). Outputs are per-phase-bin means in each leg's own phase (for estimation
and adaptation), the sum of squared true active torque (for metrics) and a decimated time-major record.
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.control.impedance import impedance_current
from cogait.control.pd import pd_current
from cogait.gait.nominal import fourier_series
from cogait.models.drive import KM, LEAD, drive_torque, joint_friction_torque, transmission_gain
from cogait.models.noise import standard_normal
from cogait.models.two_link import ankle_jacobian, forward_dynamics, inverse_dynamics
from cogait.patient.treadmill import ground_force
from cogait.patient.virtual_patient import patient_phase

# controller array layout
MODE, KP_H, KP_K, KD_H, KD_K, IMP_K_H, IMP_K_K, IMP_D_H, IMP_D_K, FORCE_KP, FORCE_KI, FEEDFORWARD, VEL_ALPHA = (
    range(13))
N_CTRL = 13
MODE_POSITION = 0.0
MODE_IMPEDANCE = 1.0

# state layout per leg
Q1, Q2, QD1, QD2, QM1_PREV, QM2_PREV, VF1, VF2, INT1, INT2, TAUM1, TAUM2 = range(12)
N_STATE = 12

# bin quantities
BIN_TAU_MEAS, BIN_Q_MEAS, BIN_Q_REF, BIN_TAU_ACT = range(4)
N_BIN_QUANTITIES = 4

# record columns: time, then for leg l, joint j: base 1 + 8 l + 4 j + (q, q_ref, tau_act, tau_meas)
N_RECORD_COLUMNS = 17


@numba.njit(cache=True, nogil=True)
def run_stride(n, dt, n_sub, blend_n, ref_old, ref_new, coeffs, period, legs_true, leg_model, drives,
               joint_fric, ctrl, patient, patient_active, treadmill, noise_sigma, noise_table, rng_state,
               state, bins, counts, act_sq, record, record_every, k0):
    """Simulate one stride of ``n`` samples in place; returns the number of record rows written.

    ``state`` (2, N_STATE) is read and updated; ``bins`` (N_BIN_QUANTITIES, 2, n_bins, 2) and
    ``counts`` (2, n_bins) receive per-bin sums (divide by counts for means); ``act_sq`` (2, 2) the
    sum of squared true active torque; ``record`` rows every ``record_every`` global samples (k0 is
    the global index of this stride's first sample).
    """
    n_bins = counts.shape[1]
    rate = 1.0 / (n * dt)  # du/dt [1/s]
    h = dt / n_sub
    inv_blend = 1.0 / (blend_n * dt)
    rows = 0
    q_ref = np.empty(2)
    qd_ref = np.empty(2)
    qdd_ref = np.empty(2)
    q_des = np.empty(2)
    qd_des = np.empty(2)
    current = np.empty(2)
    tau_bs = np.empty(2)
    tau_act = np.empty(2)
    sigma_q = noise_sigma[0]
    sigma_f = noise_sigma[1]
    for k in range(n):
        s = k / n
        x = min(k / blend_n, 1.0)
        blend = x * x * (3.0 - 2.0 * x)
        dblend = 6.0 * x * (1.0 - x) * inv_blend if x < 1.0 else 0.0
        ddblend = (6.0 - 12.0 * x) * inv_blend * inv_blend if x < 1.0 else 0.0
        kg = k0 + k
        do_record = kg % record_every == 0 and rows < record.shape[0]
        if do_record:
            record[rows, 0] = kg * dt
        for leg in range(2):
            u = s + 0.5 * leg
            if u >= 1.0:
                u -= 1.0
            b = min(int(u * n_bins), n_bins - 1)
            lp = legs_true[leg]
            st = state[leg]
            for j in range(2):
                # reference, eq. (5), with the blended parameters
                a_old = ref_old[3 * j]
                d_old = ref_old[3 * j + 2]
                da = ref_new[3 * j] - a_old
                dd = ref_new[3 * j + 2] - d_old
                a = a_old + da * blend
                f, df, d2f, _ = fourier_series(u, coeffs[j])
                q_ref[j] = a * f + d_old + dd * blend
                qd_ref[j] = a * df * rate + da * dblend * f + dd * dblend
                qdd_ref[j] = a * d2f * rate * rate + 2.0 * da * dblend * df * rate + (da * f + dd) * ddblend
                # the patient's desired motion (own a, c, d), re-synchronised at heel strike
                ratio = n * dt / (patient[3 * j + 1] * period)
                v, dv = patient_phase(u, ratio, patient[10])
                fp, dfp, _, _ = fourier_series(v, coeffs[j])
                q_des[j] = patient[3 * j] * fp + patient[3 * j + 2]
                qd_des[j] = patient[3 * j] * dfp * dv * rate
            # sensors: potentiometer angles with noise, filtered finite-difference velocity
            qm1 = st[Q1] + sigma_q * standard_normal(noise_table, rng_state)
            qm2 = st[Q2] + sigma_q * standard_normal(noise_table, rng_state)
            alpha = ctrl[VEL_ALPHA]
            st[VF1] = alpha * st[VF1] + (1.0 - alpha) * (qm1 - st[QM1_PREV]) / dt
            st[VF2] = alpha * st[VF2] + (1.0 - alpha) * (qm2 - st[QM2_PREV]) / dt
            st[QM1_PREV] = qm1
            st[QM2_PREV] = qm2
            # controller -> motor current (held over the control period)
            if ctrl[MODE] == MODE_POSITION:
                current[0] = pd_current(q_ref[0], qd_ref[0], qm1, st[VF1], ctrl[KP_H], ctrl[KD_H])
                current[1] = pd_current(q_ref[1], qd_ref[1], qm2, st[VF2], ctrl[KP_K], ctrl[KD_K])
            else:
                ff1 = 0.0
                ff2 = 0.0
                if ctrl[FEEDFORWARD] != 0.0:
                    ff1, ff2 = inverse_dynamics(q_ref[0], q_ref[1], qd_ref[0], qd_ref[1], qdd_ref[0],
                                                qdd_ref[1], leg_model)
                tpa1 = transmission_gain(qm1, drives[0]) * drives[0][KM]
                tpa2 = transmission_gain(qm2, drives[1]) * drives[1][KM]
                current[0], st[INT1] = impedance_current(ff1, q_ref[0], qd_ref[0], qm1, st[VF1], st[TAUM1],
                                                         st[INT1], ctrl[IMP_K_H], ctrl[IMP_D_H],
                                                         ctrl[FORCE_KP], ctrl[FORCE_KI], tpa1, dt)
                current[1], st[INT2] = impedance_current(ff2, q_ref[1], qd_ref[1], qm2, st[VF2], st[TAUM2],
                                                         st[INT2], ctrl[IMP_K_K], ctrl[IMP_D_K],
                                                         ctrl[FORCE_KP], ctrl[FORCE_KI], tpa2, dt)
            # plant: eq. (1a) with the true orthosis + patient segments, semi-implicit Euler
            fx, fz = ground_force(u, treadmill)
            act1 = 0.0
            act2 = 0.0
            for sub in range(n_sub):
                q1 = st[Q1]
                q2 = st[Q2]
                qd1 = st[QD1]
                qd2 = st[QD2]
                tau_bs[0] = drive_torque(current[0], q1, qd1, drives[0])
                tau_bs[1] = drive_torque(current[1], q2, qd2, drives[1])
                if patient_active:
                    tau_act[0] = patient[6] * (q_des[0] - q1) + patient[8] * (qd_des[0] - qd1)
                    tau_act[1] = patient[7] * (q_des[1] - q2) + patient[9] * (qd_des[1] - qd2)
                else:
                    tau_act[0] = 0.0
                    tau_act[1] = 0.0
                jx1, jx2, jz1, jz2 = ankle_jacobian(q1, q2, lp)
                tau1 = (tau_bs[0] + tau_act[0] + jx1 * fx + jz1 * fz
                        - joint_friction_torque(qd1, joint_fric[0]))
                tau2 = (tau_bs[1] + tau_act[1] + jx2 * fx + jz2 * fz
                        - joint_friction_torque(qd2, joint_fric[1]))
                qdd1, qdd2 = forward_dynamics(q1, q2, qd1, qd2, tau1, tau2, lp)
                st[QD1] = qd1 + h * qdd1
                st[QD2] = qd2 + h * qdd2
                st[Q1] = q1 + h * st[QD1]
                st[Q2] = q2 + h * st[QD2]
                if sub == 0:
                    # force sensors in series with the drives: axial force noise through the lever arm
                    lever1 = transmission_gain(q1, drives[0]) * drives[0][LEAD] / (2.0 * np.pi)
                    lever2 = transmission_gain(q2, drives[1]) * drives[1][LEAD] / (2.0 * np.pi)
                    st[TAUM1] = tau_bs[0] + sigma_f * lever1 * standard_normal(noise_table, rng_state)
                    st[TAUM2] = tau_bs[1] + sigma_f * lever2 * standard_normal(noise_table, rng_state)
                    act1 = tau_act[0]
                    act2 = tau_act[1]
            counts[leg, b] += 1.0
            bins[BIN_TAU_MEAS, leg, b, 0] += st[TAUM1]
            bins[BIN_TAU_MEAS, leg, b, 1] += st[TAUM2]
            bins[BIN_Q_MEAS, leg, b, 0] += qm1
            bins[BIN_Q_MEAS, leg, b, 1] += qm2
            bins[BIN_Q_REF, leg, b, 0] += q_ref[0]
            bins[BIN_Q_REF, leg, b, 1] += q_ref[1]
            bins[BIN_TAU_ACT, leg, b, 0] += act1
            bins[BIN_TAU_ACT, leg, b, 1] += act2
            act_sq[leg, 0] += act1 * act1
            act_sq[leg, 1] += act2 * act2
            if do_record:
                base = 1 + 8 * leg
                record[rows, base] = qm1
                record[rows, base + 1] = q_ref[0]
                record[rows, base + 2] = act1
                record[rows, base + 3] = st[TAUM1]
                record[rows, base + 4] = qm2
                record[rows, base + 5] = q_ref[1]
                record[rows, base + 6] = act2
                record[rows, base + 7] = st[TAUM2]
        if do_record:
            rows += 1
    return rows
