"""The Lokomat's fused stride kernel: the composition of :mod:`cogait.devices.lokomat.composition`, fused.

It runs the same per-sample roles (reference, sensors, controller with its actuator map, patient, plant)
for one stride of n samples, from the right heel strike to the next, and fills the same samples and
states, but as one straight block of arithmetic built for the CPU's parallelism, where the composition is
written for reading. tests/test_fast_kernel.py checks that both give the same whole trials; benchmarks/
measures what the fusion buys (``make bench`` prints the ratio). It is private to the Lokomat package.

What makes it fast:
- each sample steps all four joints in one SIMD register, lanes right hip, left hip, right knee, left knee
  (:mod:`lanes`; the models' inline kernels run on such quads unchanged, each joint with its own drive and
  friction parameters); the legs' dynamics, which couple each leg's hip with its knee, run on (right,
  left) pairs split from the quads;
- the stride's nominal gait, the patient's desired motion and the treadmill force are read in order from
  the stride's :mod:`profile` (filled once per stride length) instead of interpolated per sample; the
  feedforward reads the treadmill force there too, so the kernel requires the controller's treadmill model
  to be the world's (it is in every cogait scenario; the composition keeps them apart);
- the per-sample code has no branch (the controller's mode reaches :func:`_stride` as a constant; the
  treadmill and the patient's onset act through factors), and the plant's serial chain (angle -> K_T ->
  drive torque -> acceleration -> angle) adds its late terms last;
- each angle's sine and cosine are carried along and rotated by each step's small increment
  (:mod:`cogait.models.rotation`), and so are its linkage angle's (for K_T) and the reference's (for the
  feedforward torque); all are re-anchored exactly at the stride start.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.np.unsafe.ndarray import to_fixed_tuple

from cogait.adaptation.jezernik2004.parameterisation import A_INDEX, D_INDEX
from cogait.control.joint_impedance import impedance_torque
from cogait.control.joint_pd import pd_command
from cogait.devices.lokomat._fast.drive import (
    current_terms_psi,
    drive_torque_split_sq,
    linkage_angle_trig,
    transmission_terms_psi,
)
from cogait.devices.lokomat._fast.lanes import (
    halves,
    join,
    lane,
    load_quad,
    quad,
    splat_quad,
    store_quad3,
    swap_halves,
    zip_joints,
    zip_pairs,
)
from cogait.devices.lokomat._fast.patient import patient_torques, springs_lanes
from cogait.devices.lokomat._fast.profile import D2F, DES, DESD, DF, FORCE_X, FORCE_Z, N_COLUMNS, N_LANES, F
from cogait.devices.lokomat.channels import (
    CONTROLLER,
    CONTROLLER_STATE,
    PLANT_STATE,
    QUANTITIES,
    SAMPLES,
    SENSOR_NOISE,
    SENSOR_STATE,
    ControllerModel,
    Sensors,
    World,
)
from cogait.devices.stride_loop import bin_means
from cogait.models.drive import (
    FORCE_ARM,
    GAIN_SCALE,
    N_DRIVE_PARAMS,
    N_JOINT_FRICTION_PARAMS,
    ROTOR,
    joint_friction_torque,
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

_C = CONTROLLER.ix
_SD = SENSOR_NOISE.ix
_A1, _D1, _A2, _D2 = A_INDEX[0], D_INDEX[0], A_INDEX[1], D_INDEX[1]  # eq. (5)'s a and d per joint
_P = PLANT_STATE.ix
_S = CONTROLLER_STATE.ix
_TAU = SENSOR_STATE.ix.drive_torque
_N_QUANTITIES = len(QUANTITIES)
_N_SAMPLES = SAMPLES.size
_ANGLE, _REFERENCE, _ACTIVE, _MEASURED = range(_N_QUANTITIES)  # SAMPLES is quantity-major in the lanes' order


# contract: multiply-adds fuse (shorter chains, one rounding); arcp: a division may become a multiplication
# by a reciprocal (hoisted when the divisor is a loop constant). Neither assumes finite values, so a
# diverging leg still shows as NaN or inf; both change results in the last bits, and with them the
# machine (FMA or not) can show in the last digits of a trial's metrics.
@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract", "arcp"})
def run_stride(impedance, n, dt, substeps, blend_n, ref_old, ref_new, profile, world, springs, controller, sensors,
               force_bias, active, plant, control_state, sensor_state, k0, samples, bins, counts, torque_profile,
               active_rms):
    """:func:`cogait.devices.lokomat.composition.run_stride` for a stride of n samples with its ``profile``
    (n, N_COLUMNS, 4); returns n. ``world``, ``controller`` and ``sensors`` are the composition's World,
    ControllerModel and Sensors as plain tuples (``tuple(world)``): numba types a namedtuple argument in Python,
    about 3 us a call each, a plain tuple in C. ``springs`` is the world's patient as
    :func:`cogait.devices.lokomat._fast.patient.patient_springs` gives it (its type picks the coupling).

    It also bins the stride as it runs, as the stride loop would from the samples (:func:`cogait.devices.
    stride_loop.summarise_samples`): the measured torque's mean per phase bin of each leg (``bins`` and ``counts``
    of :func:`cogait.devices.stride_loop.phase_bins`), averaged over the legs, into ``torque_profile`` (n_bins, 2
    joints), and the RMS true active torque per joint into ``active_rms`` (2,). Beside the plant's serial chain
    these sums cost nothing; a pass over the samples afterwards cost 5-8 % of a PD trial (measured)."""
    world, controller, sensors = World(*world), ControllerModel(*controller), Sensors(*sensors)
    legs, drives, friction = world.legs, world.drives, world.friction
    treadmill = world.treadmill
    gains, model_leg, model_drives = controller.gains, controller.model_leg, controller.model_drives
    model_treadmill = controller.model_treadmill
    sigma, noise_table, noise_key = sensors.sigma, sensors.noise_table, sensors.noise_key
    if (profile.shape[0] != n or profile.shape[1] != N_COLUMNS or profile.shape[2] != N_LANES
            or drives.shape[1] != N_DRIVE_PARAMS or friction.shape[1] != N_JOINT_FRICTION_PARAMS
            or legs.shape[1] != N_PARAMS or model_leg.shape[0] != N_PARAMS or samples.shape[0] < n
            or samples.shape[1] != _N_SAMPLES or force_bias.shape[0] != 2 or force_bias.shape[1] != 2
            or bins.shape[0] != 2 or bins.shape[1] != n or counts.shape[0] != 2
            or counts.shape[1] != torque_profile.shape[0] or torque_profile.shape[1] != 2 or active_rms.shape[0] != 2
            or np.any(model_drives != drives) or np.any(model_treadmill != treadmill)
            or gains[0, _C.velocity_alpha] != gains[1, _C.velocity_alpha]
            or gains[0, _C.feedforward] != gains[1, _C.feedforward]):
        raise ValueError("run_stride: the profile must have n rows, the packed drives, frictions and legs their "
                         "full length, samples room for n rows, force_bias (2, 2), the controller's drive "
                         "and treadmill models must be the world's, and both joints must share one velocity filter "
                         "and one feedforward switch; bins (2, n), counts (2, n_bins), torque_profile (n_bins, 2) "
                         "and active_rms (2,)")
    samples_q = samples.reshape((samples.shape[0], _N_QUANTITIES, N_LANES))
    sums = np.zeros((2, counts.shape[1], 2))  # (legs, bins, joints)
    # the controller's mode passed as a constant: the compiler specialises the loop on it, so the per-sample
    # code has no branch left for it (the substep count stays a variable: specialising on one substep
    # gained nothing and doubled the compile time)
    if impedance:
        squares = _stride(False, substeps, n, dt, blend_n, ref_old, ref_new, profile, legs, model_leg, drives,
                          friction, gains, springs, active, sigma, noise_table, noise_key, force_bias, plant,
                          control_state, sensor_state, samples_q, k0, bins, sums)
    else:
        squares = _stride(True, substeps, n, dt, blend_n, ref_old, ref_new, profile, legs, model_leg, drives,
                          friction, gains, springs, active, sigma, noise_table, noise_key, force_bias, plant,
                          control_state, sensor_state, samples_q, k0, bins, sums)
    bin_means(sums, counts, torque_profile)
    for joint in range(2):
        active_rms[joint] = np.sqrt((lane(squares, 2 * joint) + lane(squares, 2 * joint + 1)) / (2 * n))
    return n


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract", "arcp"})
def _stride(position, substeps, n, dt, blend_n, ref_old, ref_new, profile, legs_true, leg_model, drives, joint_fric,
            gains_array, springs, patient_active, noise_sigma, noise_table, noise_key, force_offset, plant,
            control_state, sensor_state, samples, k0, bins, sums):
    """:func:`run_stride` for PD (``position`` True) or impedance control with ``substeps`` plant steps per
    sample; adds the measured torques into their legs' ``bins`` in ``sums`` (legs, bins, joints) and returns
    the true active torques' sums of squares (a quad)."""
    rate = 1.0 / (n * dt)  # du/dt [1/s]
    inv_blend_n = 1.0 / blend_n
    inv_blend = 1.0 / (blend_n * dt)
    key = noise_key[0]
    g_h, g_k = gains_array[0], gains_array[1]
    alpha = g_h[_C.velocity_alpha]
    # constants as tuples: values in registers, not array loads repeated after every store
    a_old = quad(ref_old[_A1], ref_old[_A1], ref_old[_A2], ref_old[_A2])
    d_old = quad(ref_old[_D1], ref_old[_D1], ref_old[_D2], ref_old[_D2])
    da_h, da_k = ref_new[_A1] - ref_old[_A1], ref_new[_A2] - ref_old[_A2]
    dd_h, dd_k = ref_new[_D1] - ref_old[_D1], ref_new[_D2] - ref_old[_D2]
    da = quad(da_h, da_h, da_k, da_k)
    dd = quad(dd_h, dd_h, dd_k, dd_k)
    h = dt / substeps  # the plant's step [s]
    consts = (rate, noise_sigma[_SD.angle], noise_sigma[_SD.force], alpha, (1.0 - alpha) / dt, h, dt,
              1.0 if patient_active else 0.0, h * h, 1.0 / h, 1.0 / (h * h))
    gains = zip_joints((g_h[_C.kp], g_h[_C.kd], g_h[_C.stiffness], g_h[_C.damping], g_h[_C.force_kp],
                        g_h[_C.force_ki]),
                       (g_k[_C.kp], g_k[_C.kd], g_k[_C.stiffness], g_k[_C.damping], g_k[_C.force_kp],
                        g_k[_C.force_ki]))
    feedforward = 1.0 if g_h[_C.feedforward] != 0.0 else 0.0
    pat = springs_lanes(springs)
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
    plant_lc = zip_pairs(leg_constants(legs[0]), leg_constants(legs[1]))
    st = _load(plant, control_state, sensor_state, ref_old, profile, drive_h, drive_k)
    squares = splat_quad(0.0)
    for k in range(n):
        # the reference parameters, blended over the first blend_n samples (a smoothstep in time)
        x = 1.0 if k >= blend_n else k * inv_blend_n  # exactly 1 after the blend: no stray acceleration
        blend = x * x * (3.0 - 2.0 * x)
        dblend = 6.0 * x * (1.0 - x) * inv_blend
        ddblend = (6.0 - 12.0 * x) * inv_blend * inv_blend if x < 1.0 else 0.0
        ref = (a_old + da * blend, d_old + dd * blend, da, dd, dblend, ddblend, feedforward)
        st, act, qr = _joints_sample(position, st, profile, k, ref, consts, gains, pat, drive, fric, leg, plant_lc,
                                     model_lc, model_leg, offset, noise_table, key, 2 * (k0 + k), substeps)
        store_quad3(samples, k, _ANGLE, st[4])
        store_quad3(samples, k, _REFERENCE, qr)
        store_quad3(samples, k, _ACTIVE, act)
        store_quad3(samples, k, _MEASURED, st[7])
        right, left = bins[0, k], bins[1, k]
        sums[0, right, 0] += lane(st[7], 0)
        sums[1, left, 0] += lane(st[7], 1)
        sums[0, right, 1] += lane(st[7], 2)
        sums[1, left, 1] += lane(st[7], 3)
        squares = squares + act * act
    _store(plant, control_state, sensor_state, st)
    return squares


@numba.njit(cache=True, nogil=True, inline="always")
def _joints_sample(position, st, profile, k, ref, consts, gains, pat, drive, fric, leg, plant, model_lc, leg_model,
                   force_offset, noise_table, key, counter, substeps):
    """One control sample of all four joints, lane by lane (:mod:`cogait.devices.lokomat._fast.lanes`; lanes right hip,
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
        i = pd_command(qr, qdr, qm, vf, kp, kd)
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
        tau_command, integral = impedance_torque(feedforward * join(ff_h, ff_k), qr, qdr, qm, vf, taum, integral,
                                                 imp_k, imp_d, force_kp, force_ki, dt)
        i = tau_command * amps_per_nm + rotor_i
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
        act = active * patient_torques(pat, q, qd, des, desd)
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
def _quad_of(array, field):
    """A (legs, joints, fields) array's ``field`` of the four joints, as a quad in the lanes' order."""
    return quad(array[0, 0, field], array[1, 0, field], array[0, 1, field], array[1, 1, field])


@numba.njit(cache=True, nogil=True, inline="always")
def _load(plant, control_state, sensor_state, ref_old, profile, drive_h, drive_k):
    """The state tuple of quads, sines and cosines anchored exactly (the reference's at its first sample,
    the linkage angles' from the joints')."""
    q = _quad_of(plant, _P.angle)
    qd = _quad_of(plant, _P.velocity)
    qm_prev = _quad_of(control_state, _S.previous_angle)
    vf = _quad_of(control_state, _S.velocity)
    integral = _quad_of(control_state, _S.force_integral)
    taum = _quad_of(sensor_state, _TAU)
    s = quad(np.sin(lane(q, 0)), np.sin(lane(q, 1)), np.sin(lane(q, 2)), np.sin(lane(q, 3)))
    c = quad(np.cos(lane(q, 0)), np.cos(lane(q, 1)), np.cos(lane(q, 2)), np.cos(lane(q, 3)))
    qr = quad(ref_old[_A1] * profile[0, F, 0] + ref_old[_D1], ref_old[_A1] * profile[0, F, 1] + ref_old[_D1],
              ref_old[_A2] * profile[0, F, 2] + ref_old[_D2], ref_old[_A2] * profile[0, F, 3] + ref_old[_D2])
    sr = quad(np.sin(lane(qr, 0)), np.sin(lane(qr, 1)), np.sin(lane(qr, 2)), np.sin(lane(qr, 3)))
    cr = quad(np.cos(lane(qr, 0)), np.cos(lane(qr, 1)), np.cos(lane(qr, 2)), np.cos(lane(qr, 3)))
    cp, sp = linkage_angle_trig(c, s, zip_joints(drive_h, drive_k))
    return (q, qd, s, c, qm_prev, vf, integral, taum, sr, cr, qr, sp, cp)


@numba.njit(cache=True, nogil=True, inline="always")
def _store(plant, control_state, sensor_state, st):
    """Write the state tuple's quads back into the state arrays (legs, joints, fields)."""
    q, qd, _, _, qm, vf, integral, taum = st[:8]
    for leg in range(2):
        for joint in range(2):
            j = 2 * joint + leg
            plant[leg, joint, _P.angle] = lane(q, j)
            plant[leg, joint, _P.velocity] = lane(qd, j)
            control_state[leg, joint, _S.previous_angle] = lane(qm, j)
            control_state[leg, joint, _S.velocity] = lane(vf, j)
            control_state[leg, joint, _S.force_integral] = lane(integral, j)
            sensor_state[leg, joint, _TAU] = lane(taum, j)
