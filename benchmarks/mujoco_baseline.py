"""The benchmark's baseline: the same Lokomat plant stepped by MuJoCo from a Python loop.

:class:`MujocoStrideRunner` has the signature of :func:`cogait.devices.lokomat.kernel.run_stride`, so
``simulate(config, stride_runner=runner)`` runs the same trial (same estimator, adaptation, metrics)
with the per-sample work done the way a Python user of MuJoCo would: a Python loop over samples that
evaluates the same controller, drive, friction and patient functions (cogait's own, called from
Python) and hands the joint torques to ``mujoco.mj_step``. MuJoCo integrates the four hinges of the
two legs (same segments, semi-implicit Euler at the same 1 ms); the drives' reflected rotor inertia is
the hinges' armature, updated every step. The treadmill torque is not modelled here (it is off by
default).
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from cogait.body.anthropometry import Person, leg_segments
from cogait.control.impedance import impedance_current
from cogait.control.pd import pd_current
from cogait.devices.lokomat import kernel as K
from cogait.devices.lokomat.profile import BIN
from cogait.gait.phase_table import interpolate
from cogait.models.drive import (
    FORCE_ARM,
    KM,
    ROTOR,
    drive_torque_gain,
    joint_friction_torque,
    transmission_gain_slope_trig,
)
from cogait.models.two_link import inverse_dynamics
from cogait.patient.virtual_patient import PREFERRED_STRIDE, desired_motion


def two_legs_mjcf(legs: np.ndarray, dt: float) -> str:
    """Two planar two-link legs hanging from fixed hips (hinge about -y for the hip, +y for the knee)."""
    bodies = []
    for i, p in enumerate(legs):
        m1, l1, r1, i1, m2, l2, r2, i2, _ = (float(x) for x in p)
        bodies.append(f"""
    <body name="thigh{i}" pos="0 {0.2 * i} 0">
      <joint name="hip{i}" type="hinge" axis="0 -1 0"/>
      <inertial pos="0 0 {-r1!r}" mass="{m1!r}" diaginertia="{i1!r} {i1!r} {i1!r}"/>
      <body name="shank{i}" pos="0 0 {-l1!r}">
        <joint name="knee{i}" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 {-r2!r}" mass="{m2!r}" diaginertia="{i2!r} {i2!r} {i2!r}"/>
      </body>
    </body>""")
    g = float(legs[0][8])
    return f"""<mujoco model="lokomat_two_legs">
  <option gravity="0 0 {-g!r}" timestep="{dt!r}" integrator="Euler">
    <flag contact="disable"/>
  </option>
  <worldbody>{''.join(bodies)}
  </worldbody>
</mujoco>"""


def bare_stepping_s(simulated_s: float, dt: float) -> float:
    """Seconds for a Python loop that only hands MuJoCo the joint torques and steps the two legs, for
    ``simulated_s`` of simulated time at ``dt``: what every MuJoCo Python loop pays before its controller."""
    legs = np.stack([leg_segments(Person()).pack()] * 2)
    model = mujoco.MjModel.from_xml_string(two_legs_mjcf(legs, dt))
    data = mujoco.MjData(model)
    tau = np.zeros(model.nv)
    start = time.perf_counter()
    for _ in range(int(round(simulated_s / dt))):
        data.qfrc_applied[:] = tau
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def _lerp(table, u):
    i, w = interpolate(table, u)
    return table[i] + w * (table[i + 1] - table[i])


class MujocoStrideRunner:
    """A drop-in for ``kernel.run_stride`` that steps MuJoCo from Python, one sample at a time."""

    def __init__(self, seed: int = 0):
        self._model = None
        self._data = None
        self._rng = np.random.default_rng(seed)

    def _ensure_model(self, legs, dt, state):
        if self._model is None:
            self._model = mujoco.MjModel.from_xml_string(two_legs_mjcf(legs, dt))
            self._data = mujoco.MjData(self._model)
            self._data.qpos[:] = state[:, [K.Q1, K.Q2]].ravel()
            self._data.qvel[:] = state[:, [K.QD1, K.QD2]].ravel()

    def __call__(self, n, dt, n_sub, blend_n, ref_old, ref_new, table, profile, legs_true, leg_model, drives,
                 joint_fric, ctrl, patient, patient_active, treadmill, noise_sigma, noise_table, noise_key,
                 force_offset, state, bins, counts, act_sq, record, record_every, k0):
        if treadmill[0] != 0.0:
            # the estimator expects the treadmill's load (simulate), which this plant does not apply
            raise NotImplementedError("the MuJoCo baseline has no treadmill load: run it with the treadmill off")
        if k0 == 0:  # a new trial: its own legs and initial state
            self._model = None
        self._ensure_model(legs_true, dt, state)
        model, data = self._model, self._data
        rate = 1.0 / (n * dt)
        ratio = n * dt / patient[PREFERRED_STRIDE]
        inv_blend = 1.0 / (blend_n * dt)
        alpha = ctrl[K.VEL_ALPHA]
        position_mode = ctrl[K.MODE] == K.MODE_POSITION
        sigma_q, sigma_f = float(noise_sigma[0]), float(noise_sigma[1])
        tau = np.zeros(4)
        pending = []
        rows = 0
        for k in range(n):
            s = k / n
            x = 1.0 if k >= blend_n else k * (1.0 / blend_n)
            blend = x * x * (3.0 - 2.0 * x)
            dblend = 6.0 * x * (1.0 - x) * inv_blend
            ddblend = (6.0 - 12.0 * x) * inv_blend * inv_blend if x < 1.0 else 0.0
            kg = k0 + k
            do_record = kg % record_every == 0 and rows < record.shape[0]
            noise = self._rng.standard_normal(8)
            qpos = data.qpos
            qvel = data.qvel
            for leg in range(2):
                st = state[leg]
                u = (s + 0.5 * leg) % 1.0
                b = int(profile[k, BIN, leg])  # the stride's phase bins, as the kernel files them
                rt = _lerp(table, u)
                q_des = [0.0, 0.0]
                qd_des = [0.0, 0.0]
                q_des[0], q_des[1], qd_des[0], qd_des[1] = desired_motion(u, rate, ratio, table, patient)
                q_ref, qd_ref, qdd_ref = [], [], []
                for j in range(2):
                    a = ref_old[3 * j] + (ref_new[3 * j] - ref_old[3 * j]) * blend
                    da = ref_new[3 * j] - ref_old[3 * j]
                    dd = ref_new[3 * j + 2] - ref_old[3 * j + 2]
                    f, df, d2f = rt[3 * j], rt[3 * j + 1], rt[3 * j + 2]
                    q_ref.append(a * f + ref_old[3 * j + 2] + dd * blend)
                    qd_ref.append(a * df * rate + (da * f + dd) * dblend)
                    qdd_ref.append(a * d2f * rate * rate + 2.0 * da * dblend * df * rate
                                   + (da * f + dd) * ddblend)
                q = (qpos[2 * leg], qpos[2 * leg + 1])
                qd = (qvel[2 * leg], qvel[2 * leg + 1])
                qm = (q[0] + sigma_q * noise[4 * leg], q[1] + sigma_q * noise[4 * leg + 1])
                st[K.VF1] = alpha * st[K.VF1] + (1.0 - alpha) * (qm[0] - st[K.QM1_PREV]) / dt
                st[K.VF2] = alpha * st[K.VF2] + (1.0 - alpha) * (qm[1] - st[K.QM2_PREV]) / dt
                st[K.QM1_PREV], st[K.QM2_PREV] = qm
                vf = (st[K.VF1], st[K.VF2])
                if position_mode:
                    current = [pd_current(q_ref[0], qd_ref[0], qm[0], vf[0], ctrl[K.KP_H], ctrl[K.KD_H]),
                               pd_current(q_ref[1], qd_ref[1], qm[1], vf[1], ctrl[K.KP_K], ctrl[K.KD_K])]
                else:
                    ff = (inverse_dynamics(q_ref[0], q_ref[1], qd_ref[0], qd_ref[1], qdd_ref[0], qdd_ref[1],
                                           leg_model) if ctrl[K.FEEDFORWARD] else (0.0, 0.0))
                    current = []
                    for j, (kk, dk, integ, taum) in enumerate(((K.IMP_K_H, K.IMP_D_H, K.INT1, K.TAUM1),
                                                               (K.IMP_K_K, K.IMP_D_K, K.INT2, K.TAUM2))):
                        k_tm, dk_tm = transmission_gain_slope_trig(math.cos(qm[j]), math.sin(qm[j]), drives[j])
                        qdd_ff = qdd_ref[j] if ctrl[K.FEEDFORWARD] else 0.0
                        rotor_current = drives[j][ROTOR] * (k_tm * qdd_ff + dk_tm * vf[j] ** 2) / drives[j][KM]
                        amps_per_nm = 1.0 / (k_tm * drives[j][KM])
                        i, st[integ] = impedance_current(ff[j], q_ref[j], qd_ref[j], qm[j], vf[j], st[taum],
                                                         st[integ], ctrl[kk], ctrl[dk], ctrl[K.FORCE_KP],
                                                         ctrl[K.FORCE_KI], amps_per_nm, rotor_current, dt)
                        current.append(i)
                for j in range(2):
                    # eq. (1b) at the motor side; the rotor's reflected inertia J_m K_T^2 goes to MuJoCo as
                    # the hinge's armature, its velocity torque J_m K_T K_T' q_dot^2 as an applied force
                    c, s_ = math.cos(q[j]), math.sin(q[j])
                    k_t, dk_t = transmission_gain_slope_trig(c, s_, drives[j])
                    rotor = drives[j][ROTOR]
                    motor = drive_torque_gain(current[j], k_t, qd[j], drives[j]) - rotor * k_t * dk_t * qd[j] ** 2
                    act = (patient[6 + j] * (q_des[j] - q[j]) + patient[8 + j] * (qd_des[j] - qd[j])
                           if patient_active else 0.0)
                    dof = 2 * leg + j
                    tau[dof] = motor + act - joint_friction_torque(qd[j], joint_fric[j])
                    model.dof_armature[dof] = rotor * k_t * k_t
                    pending.append((leg, j, b, motor, k_t, act, qm[j], q_ref[j]))
                counts[leg, b] += 1.0
            data.qfrc_applied[:] = tau
            mujoco.mj_step(model, data)
            acts = []
            for leg, j, b, motor, k_t, act, qm_j, q_ref_j in pending:
                dof = 2 * leg + j
                tau_bs = motor - model.dof_armature[dof] * data.qacc[dof]  # what the force sensor sees
                force = sigma_f * noise[4 * leg + 2 + j] + force_offset[leg, j]  # the axial force's noise and bias
                taum = tau_bs + k_t * drives[j][FORCE_ARM] * force
                state[leg, K.TAUM1 + j] = taum
                bins[leg, b, j] += taum
                act_sq[leg, j] += act * act
                acts.append((qm_j, q_ref_j, act, taum))
            pending.clear()
            if do_record:
                record[rows, 0] = kg * dt
                record[rows, 1:] = np.ravel(acts)
                rows += 1
        state[:, K.Q1] = data.qpos[0::2]
        state[:, K.Q2] = data.qpos[1::2]
        state[:, K.QD1] = data.qvel[0::2]
        state[:, K.QD2] = data.qvel[1::2]
        return rows
