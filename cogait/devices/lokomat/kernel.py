"""The bilateral Lokomat closed loop at 1 kHz for one stride: a numba kernel.

Per sample and leg: reference of eq. (5) (a and d blended smoothly from the previous stride's set over
the first ``blend_n`` samples so that an update never steps the reference angle), the virtual patient's
desired motion and active torque, sensors with noise, PD (eq. 2) or impedance (eq. 17) control (its
feedforward: the model's inverse dynamics and the expected treadmill load along the reference), the
drive of eq. (1b) with its reflected rotor inertia, joint friction, optional treadmill torque, and the
true orthosis + patient dynamics of eq. (1a), integrated by semi-implicit Euler with ``n_sub``
substeps per control sample.

Built for the CPU's parallelism: each sample steps all four joints in one SIMD register, lanes right
hip, left hip, right knee, left knee (:mod:`cogait.models.lanes`; the models' inline kernels run on
such quads unchanged, each joint with its own drive and friction parameters). The legs' dynamics,
which couple each leg's hip with its knee, run on (right, left) pairs split from the quads. The
per-sample code has no branch (the controller's mode reaches :func:`_stride` as a constant; the
treadmill and the patient's onset act through factors), and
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
from cogait.devices.lokomat.profile import BIN, D2F, DES, DESD, DF, FORCE_X, FORCE_Z, N_COLUMNS, N_LANES, F
from cogait.models.drive import (
    FORCE_ARM,
    GAIN_SCALE,
    N_DRIVE_PARAMS,
    N_JOINT_FRICTION_PARAMS,
    ROTOR,
    current_terms_psi,
    drive_torque_split_sq,
    joint_friction_torque,
    linkage_angle_trig,
    transmission_terms_psi,
)
from cogait.models.lanes import (
    halves,
    join,
    lane,
    load_quad,
    quad,
    splat_quad,
    store_quad,
    swap_halves,
    zip_joints,
    zip_pairs,
)
from cogait.models.noise import normal_quad
from cogait.models.rotation import rotate_small, rotate_small_both
from cogait.models.two_link import (
    N_PARAMS,
    ankle_jacobian_trig,
    inverse_dynamics_constants,
    leg_constants,
    mass_and_bias_constants,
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
               ctrl, patient, patient_active, treadmill, noise_sigma, noise_table, noise_key, force_offset, state,
               bins, counts, act_sq, record, record_every, k0):
    """Simulate one stride of ``n`` samples in place; returns the number of record rows written.

    ``profile`` (2, n, N_COLUMNS) is the stride's :mod:`profile` (nominal gait, patient's desired
    motion, treadmill force, phase bins); ``table`` (the phase table), ``patient`` and ``treadmill``
    are what it was filled from, for runners that compute per sample.
    ``state`` (2, N_STATE) is read and updated; ``bins`` (2, n_bins, 2) receives per-phase-bin sums of
    the measured drive torque and ``counts`` (2, n_bins) the samples per bin; ``act_sq`` (2, 2) the
    sum of squared true active torque; ``record`` rows every ``record_every`` global samples (k0 is
    the global index of this stride's first sample). ``noise_key`` (1,) uint64 is the trial's noise key
    (:mod:`cogait.models.noise`); ``force_offset`` (2 legs, hip/knee) [N] the force sensors' bias over
    this stride.
    """
    if (profile.shape[0] != n or profile.shape[1] != N_COLUMNS or profile.shape[2] != N_LANES
            or drives.shape[1] < N_DRIVE_PARAMS or joint_fric.shape[1] < N_JOINT_FRICTION_PARAMS
            or legs_true.shape[1] < N_PARAMS or leg_model.shape[0] < N_PARAMS
            or max(profile[n - 1, BIN, 0], profile[0, BIN, 1]) >= counts.shape[1]
            or force_offset.shape[0] != 2 or force_offset.shape[1] != 2):
        raise ValueError("run_stride: the profile must have n rows and the phase bins of counts, and the "
                         "packed drives, frictions and legs their full length, and force_offset (2, 2)")
    # the controller's mode passed as a constant: the compiler specialises the loop on it, so the per-sample
    # code has no branch left for it (the substep count stays a variable: specialising on one substep
    # gained nothing and doubled the compile time)
    position = ctrl[MODE] == MODE_POSITION
    if position:
        return _stride(True, n_sub, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives,
                       joint_fric, ctrl, patient, patient_active, noise_sigma, noise_table, noise_key, force_offset,
                       state, bins, counts, act_sq, record, record_every, k0)
    return _stride(False, n_sub, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives,
                   joint_fric, ctrl, patient, patient_active, noise_sigma, noise_table, noise_key, force_offset, state,
                   bins, counts, act_sq, record, record_every, k0)


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract", "arcp"})
def _stride(position, substeps, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives, joint_fric,
            ctrl, patient, patient_active, noise_sigma, noise_table, noise_key, force_offset, state, bins, counts,
            act_sq, record, record_every, k0):
    """:func:`run_stride` for PD (``position`` True) or impedance control with ``substeps`` plant steps per
    sample."""
    rate = 1.0 / (n * dt)  # du/dt [1/s]
    inv_blend_n = 1.0 / blend_n
    inv_blend = 1.0 / (blend_n * dt)
    key = noise_key[0]
    alpha = ctrl[VEL_ALPHA]
    # constants as tuples: values in registers, not array loads repeated after every store
    a_old = quad(ref_old[0], ref_old[0], ref_old[3], ref_old[3])
    d_old = quad(ref_old[2], ref_old[2], ref_old[5], ref_old[5])
    da = quad(ref_new[0] - ref_old[0], ref_new[0] - ref_old[0], ref_new[3] - ref_old[3], ref_new[3] - ref_old[3])
    dd = quad(ref_new[2] - ref_old[2], ref_new[2] - ref_old[2], ref_new[5] - ref_old[5], ref_new[5] - ref_old[5])
    h = dt / substeps  # the plant's step [s]
    consts = (rate, noise_sigma[0], noise_sigma[1], alpha, (1.0 - alpha) / dt, h, dt, 1.0 if patient_active else 0.0,
              h * h, 1.0 / h, 1.0 / (h * h))
    gains = zip_joints((ctrl[KP_H], ctrl[KD_H], ctrl[IMP_K_H], ctrl[IMP_D_H], ctrl[FORCE_KP], ctrl[FORCE_KI]),
                       (ctrl[KP_K], ctrl[KD_K], ctrl[IMP_K_K], ctrl[IMP_D_K], ctrl[FORCE_KP], ctrl[FORCE_KI]))
    feedforward = 1.0 if ctrl[FEEDFORWARD] != 0.0 else 0.0
    pat = zip_joints((patient[STIFFNESS_HIP], patient[DAMPING_HIP]), (patient[STIFFNESS_KNEE], patient[DAMPING_KNEE]))
    drive_h = to_fixed_tuple(drives[0], N_DRIVE_PARAMS)
    drive_k = to_fixed_tuple(drives[1], N_DRIVE_PARAMS)
    drive = zip_joints(drive_h, drive_k)
    fric = zip_joints(to_fixed_tuple(joint_fric[0], N_JOINT_FRICTION_PARAMS),
                      to_fixed_tuple(joint_fric[1], N_JOINT_FRICTION_PARAMS))
    model_lc = leg_constants(leg_model)
    model_leg = to_fixed_tuple(leg_model, N_PARAMS)
    offset = quad(force_offset[0, 0], force_offset[1, 0], force_offset[0, 1], force_offset[1, 1])
    legs = (to_fixed_tuple(legs_true[0], N_PARAMS), to_fixed_tuple(legs_true[1], N_PARAMS))
    leg = zip_pairs(legs[0], legs[1])
    plant = zip_pairs(leg_constants(legs[0]), leg_constants(legs[1]))
    st = _load(state, ref_old, profile, drive_h, drive_k)
    act_sq_sum = splat_quad(0.0)
    # the measured drive torques per sample, filed into the phase bins after the loop: one store per
    # sample instead of six scattered read-modify-writes (about 4 % of the loop)
    measured = np.empty((n, N_LANES))
    until_record = (record_every - k0 % record_every) % record_every  # samples to the next record row
    rows = 0
    for k in range(n):
        # the reference parameters, blended over the first blend_n samples (a smoothstep in time)
        x = 1.0 if k >= blend_n else k * inv_blend_n  # exactly 1 after the blend: no stray acceleration
        blend = x * x * (3.0 - 2.0 * x)
        dblend = 6.0 * x * (1.0 - x) * inv_blend
        ddblend = (6.0 - 12.0 * x) * inv_blend * inv_blend if x < 1.0 else 0.0
        ref = (a_old + da * blend, d_old + dd * blend, da, dd, dblend, ddblend, feedforward)
        st, act, qr = _joints_sample(position, st, profile, k, ref, consts, gains, pat, drive, fric, leg, plant,
                                     model_lc, model_leg, offset, noise_table, key, 2 * (k0 + k), substeps)
        taum = st[7]
        store_quad(measured, k, taum)
        act_sq_sum = act_sq_sum + act * act
        if until_record == 0:
            if rows < record.shape[0]:
                record[rows, 0] = (k0 + k) * dt
                for side in range(2):
                    _record_leg(record, rows, 1 + 8 * side, side, st[4], qr, act, taum)
                rows += 1
            until_record = record_every
        until_record -= 1
    _file_bins(profile, measured, bins, counts)
    for side in range(2):
        act_sq[side, 0] += lane(act_sq_sum, side)
        act_sq[side, 1] += lane(act_sq_sum, 2 + side)
    _store(state, st)
    return rows


@numba.njit(cache=True, nogil=True, inline="always")
def _joints_sample(position, st, profile, k, ref, consts, gains, pat, drive, fric, leg, plant, model_lc, leg_model,
                   force_offset, noise_table, key, counter, substeps):
    """One control sample of all four joints, lane by lane (:mod:`cogait.models.lanes`; lanes right hip,
    left hip, right knee, left knee): (new state tuple, true active torque [N m], reference angle [rad]),
    each a quad. The legs' coupled dynamics (each leg's hip with its knee) run on (right, left) pairs."""
    q, qd, s, c, qm_prev, vf, integral, taum, sr, cr, qr_prev, sp, cp = st
    rate, sigma_q, sigma_f, alpha, beta, h, dt, active, h2, inv_h, inv_h2 = consts
    kp, kd, imp_k, imp_d, force_kp, force_ki = gains
    a, d, da, dd, dblend, ddblend, feedforward = ref
    # reference, eq. (5), from the stride's nominal profile
    f = load_quad(profile, k, F)
    df = load_quad(profile, k, DF)
    qr = a * f + d
    shift = da * f + dd
    qdr = a * df * rate + shift * dblend
    # the treadmill's ankle force (zero in swing and when it is off), for the plant and the feedforward
    fx = load_quad(profile, k, FORCE_X)
    fz = load_quad(profile, k, FORCE_Z)
    # sensors: potentiometer angles with noise, filtered finite-difference velocity
    rq1, rq2, rf1, rf2 = normal_quad(noise_table, key, counter)
    lq1, lq2, lf1, lf2 = normal_quad(noise_table, key, counter + 1)
    angle_noise = sigma_q * quad(rq1, lq1, rq2, lq2)
    qm = q + angle_noise
    vf = alpha * vf + beta * (qm - qm_prev)
    # controller -> motor current (held over the control period)
    if position:
        i = pd_current(qr, qdr, qm, vf, kp, kd)
    else:
        qddr = feedforward * (a * load_quad(profile, k, D2F) * (rate * rate) + 2.0 * da * dblend * df * rate
                              + shift * ddblend)
        # the reference's own sine and cosine, rotated along it (a chain apart from the plant's)
        sr, cr = rotate_small(sr, cr, qr - qr_prev)
        sr_h, sr_k = halves(sr)
        cr_h, cr_k = halves(cr)
        qdr_h, qdr_k = halves(qdr)
        qddr_h, qddr_k = halves(qddr)
        sr12 = sr_h * cr_k - cr_h * sr_k
        ff_h, ff_k = inverse_dynamics_constants(sr_h, cr_k, sr_k, sr12, qdr_h, qdr_k, qddr_h, qddr_k, model_lc)
        # and the treadmill's expected load along the reference, J^T F through the model's legs (eq. 4: the
        # drives carry it too), so that under the soft impedance the stance leg is not pushed off its reference
        fx_h, fx_k = halves(fx)
        fz_h, fz_k = halves(fz)
        jx1, jx2, jz1, jz2 = ankle_jacobian_trig(cr_h, sr_h, cr_h * cr_k + sr_h * sr_k, sr12, leg_model)
        ff_h = ff_h - (jx1 * fx_h + jz1 * fz_h)
        ff_k = ff_k - (jx2 * fx_k + jz2 * fz_k)
        # K_T at the measured angles: the linkage angles rotated by the sensor noise (the noise itself, not
        # qm - q, which would put the rotation's series on the loop's serial chain behind q)
        spm, cpm = rotate_small(sp, cp, angle_noise)
        amps_per_nm, rotor_i = current_terms_psi(cpm, spm, qddr, vf, drive)
        i, integral = impedance_current(feedforward * join(ff_h, ff_k), qr, qdr, qm, vf, taum, integral, imp_k,
                                        imp_d, force_kp, force_ki, amps_per_nm, rotor_i, dt)
    des = load_quad(profile, k, DES)
    desd = load_quad(profile, k, DESD)
    act = splat_quad(0.0)
    for sub in range(substeps):
        # plant: eq. (1a) with the true orthosis + patient segments, semi-implicit Euler. The step is
        # one serial chain (angle -> K_T -> drive torque -> acceleration -> angle), so each sum is
        # ordered to add its late terms last: K_T from the linkage angles carried along, the patient,
        # joint friction and treadmill first, the drive's Coulomb friction (which waits for K_T) last.
        s1, s2 = halves(s)
        c1, c2 = halves(c)
        s12 = s1 * c2 - c1 * s2
        act = active * (pat[0] * (des - q) + pat[1] * (desd - qd))
        # the treadmill's ankle force through J^T (zero in swing and when it is off)
        jx1, jx2, jz1, jz2 = ankle_jacobian_trig(c1, s1, c1 * c2 + s1 * s2, s12, leg)
        other = act - joint_friction_torque(qd, fric) + join(jx1, jx2) * fx + join(jz1, jz2) * fz
        kt, kt_sq, kt_slope, lsq = transmission_terms_psi(cp, sp, drive)
        qd1, qd2 = halves(qd)
        m11, m12, m22, bias1, bias2 = mass_and_bias_constants(s1, c2, s2, s12, qd1, qd2, plant)
        # M with the drives' reflected rotor inertia J_m K_T^2 on its diagonal, each leg's (hip, knee)
        # entries in the joints' lanes. h^2 / det M from (M_jj + J_m K_T^2) L^2: multiplied through by
        # both joints' L^2, det M needs neither the root nor the reciprocal of L^2 and runs beside K_T
        diag0 = join(m11, m22)
        off = join(m12, m12)
        gain_sin = drive[GAIN_SCALE] * sp
        scaled = diag0 * lsq + drive[ROTOR] * gain_sin * gain_sin
        lsq_both = lsq * swap_halves(lsq)
        h2_inv_det = (h2 * lsq_both) / (scaled * swap_halves(scaled) - off * off * lsq_both)
        diag = diag0 + drive[ROTOR] * kt_sq
        # eq. (1b) at the motor side, then the rotor's velocity torque
        smooth, coulomb = drive_torque_split_sq(i, kt, kt_sq, qd, drive)
        motor = smooth - drive[ROTOR] * kt_slope * qd * qd
        rest = (motor + other) - join(bias1, bias2)
        # adj(M) (tau - bias): a joint's row is its partner's diagonal entry times its own torque minus the
        # off-diagonal entry times its partner's; the Coulomb friction, known last, enters last
        partner = swap_halves(diag)
        numerators = (partner * rest - off * swap_halves(rest)) - partner * coulomb + off * swap_halves(coulomb)
        w = numerators * h2_inv_det  # h^2 q_ddot
        if sub == 0:
            # force sensors in series with the drives (they do not see the rotor's inertia torque):
            # the axial force's noise and bias through the lever arm
            taum = (motor - coulomb - drive[ROTOR] * kt_sq * (w * inv_h2)
                    + kt * drive[FORCE_ARM] * (sigma_f * quad(rf1, lf1, rf2, lf2) + force_offset))
        # semi-implicit Euler, q_dot += h q_ddot and q += h q_dot, from w = h^2 q_ddot
        step = h * qd + w
        qd = qd + w * inv_h
        # the joint and linkage angles move by the same step: one rotation's series serves both
        s, c, sp, cp = rotate_small_both(s, c, sp, cp, step)
        q = q + step
    return (q, qd, s, c, qm, vf, integral, taum, sr, cr, qr, sp, cp), act, qr


@numba.njit(cache=True, nogil=True, inline="always")
def _file_bins(profile, measured, bins, counts):
    """Add each sample's measured drive torques (n, lanes) to its leg's phase bin, and count the samples."""
    for k in range(measured.shape[0]):
        b_r = int(profile[k, BIN, 0])
        b_l = int(profile[k, BIN, 1])
        counts[0, b_r] += 1.0
        counts[1, b_l] += 1.0
        bins[0, b_r, 0] += measured[k, 0]
        bins[0, b_r, 1] += measured[k, 2]
        bins[1, b_l, 0] += measured[k, 1]
        bins[1, b_l, 1] += measured[k, 3]


@numba.njit(cache=True, nogil=True, inline="always")
def _load(state, ref_old, profile, drive_h, drive_k):
    """The state tuple of quads, sines and cosines anchored exactly (the reference's at its first sample,
    the linkage angles' from the joints')."""
    q = quad(state[0, Q1], state[1, Q1], state[0, Q2], state[1, Q2])
    qd = quad(state[0, QD1], state[1, QD1], state[0, QD2], state[1, QD2])
    qm_prev = quad(state[0, QM1_PREV], state[1, QM1_PREV], state[0, QM2_PREV], state[1, QM2_PREV])
    vf = quad(state[0, VF1], state[1, VF1], state[0, VF2], state[1, VF2])
    integral = quad(state[0, INT1], state[1, INT1], state[0, INT2], state[1, INT2])
    taum = quad(state[0, TAUM1], state[1, TAUM1], state[0, TAUM2], state[1, TAUM2])
    s = quad(np.sin(state[0, Q1]), np.sin(state[1, Q1]), np.sin(state[0, Q2]), np.sin(state[1, Q2]))
    c = quad(np.cos(state[0, Q1]), np.cos(state[1, Q1]), np.cos(state[0, Q2]), np.cos(state[1, Q2]))
    qr = quad(ref_old[0] * profile[0, F, 0] + ref_old[2], ref_old[0] * profile[0, F, 1] + ref_old[2],
              ref_old[3] * profile[0, F, 2] + ref_old[5], ref_old[3] * profile[0, F, 3] + ref_old[5])
    sr = quad(np.sin(lane(qr, 0)), np.sin(lane(qr, 1)), np.sin(lane(qr, 2)), np.sin(lane(qr, 3)))
    cr = quad(np.cos(lane(qr, 0)), np.cos(lane(qr, 1)), np.cos(lane(qr, 2)), np.cos(lane(qr, 3)))
    cp, sp = linkage_angle_trig(c, s, zip_joints(drive_h, drive_k))
    return (q, qd, s, c, qm_prev, vf, integral, taum, sr, cr, qr, sp, cp)


@numba.njit(cache=True, nogil=True, inline="always")
def _store(state, st):
    """Write the state tuple of quads back into ``state`` (2 legs, N_STATE)."""
    q, qd, s, c, qm, vf, integral, taum = st[:8]
    for leg in range(2):
        for joint, (i_q, i_qd, i_s, i_c, i_qm, i_vf, i_int, i_taum) in enumerate(
                ((Q1, QD1, SIN1, COS1, QM1_PREV, VF1, INT1, TAUM1), (Q2, QD2, SIN2, COS2, QM2_PREV, VF2, INT2, TAUM2))):
            j = 2 * joint + leg
            state[leg, i_q] = lane(q, j)
            state[leg, i_qd] = lane(qd, j)
            state[leg, i_s] = lane(s, j)
            state[leg, i_c] = lane(c, j)
            state[leg, i_qm] = lane(qm, j)
            state[leg, i_vf] = lane(vf, j)
            state[leg, i_int] = lane(integral, j)
            state[leg, i_taum] = lane(taum, j)


@numba.njit(cache=True, nogil=True, inline="always")
def _record_leg(record, row, base, side, qm, qr, act, taum):
    """One leg's columns of a record row from the quads' lanes: per joint, measured angle, reference angle,
    true active torque and measured drive torque."""
    for joint in range(2):
        j = 2 * joint + side
        record[row, base + 4 * joint] = lane(qm, j)
        record[row, base + 4 * joint + 1] = lane(qr, j)
        record[row, base + 4 * joint + 2] = lane(act, j)
        record[row, base + 4 * joint + 3] = lane(taum, j)
