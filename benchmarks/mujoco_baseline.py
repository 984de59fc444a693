"""The benchmark's baseline and the dynamics' cross-check: the Lokomat's plant stepped by MuJoCo from a Python loop.

:class:`MujocoBackend` is a stride backend (:class:`cogait.devices.stride_loop.StrideBackend`), so
``simulate(config, backend=MujocoBackend)`` runs the same trial (same estimator, adaptation, metrics) with
the per-sample work done the way a Python user of MuJoCo would: a Python loop over samples that calls
cogait's own controller (:class:`cogait.devices.lokomat.device.LokomatController`), sensor steps
(:mod:`cogait.devices.lokomat.sensors`) and virtual patient, and hands the joint torques to
``mujoco.mj_step``. MuJoCo integrates the four hinges of the two legs (same segments, semi-implicit Euler at
the same 1 ms); the drives' reflected rotor inertia is the hinges' armature, updated every step. The
treadmill load is not modelled here (it is off by default), and the plant takes one step per sample.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from cogait.body.anthropometry import Person, leg_segments
from cogait.devices.lokomat.channels import (
    ACTIVE_TORQUE,
    ANGLE,
    MEASURED_TORQUE,
    PLANT_STATE,
    REFERENCE,
    SAMPLES,
    SENSOR_NOISE,
    SENSOR_STATE,
)
from cogait.devices.lokomat.composition import sense_angles
from cogait.devices.lokomat.device import LokomatController
from cogait.devices.lokomat.reference import leg_phase
from cogait.devices.lokomat.sensors import measured_torque, noise_draws
from cogait.devices.stride_loop import Stride
from cogait.errors import ConfigError
from cogait.models.drive import DRIVE, drive_torque, joint_friction_torque, transmission_gain_and_slope
from cogait.patient.stance_load import TREADMILL
from cogait.patient.virtual_patient import PATIENT, desired_motion, patient_torque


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


class MujocoBackend:
    """Strides of the trial (:class:`cogait.devices.lokomat.trial.LokomatTrial`) with MuJoCo as the plant."""

    def __init__(self, trial, params0: np.ndarray):
        if trial.world.treadmill[TREADMILL.ix.peak_force] != 0.0:
            raise ConfigError("treadmill.enabled", True, "false: the MuJoCo baseline applies no treadmill load")
        if trial.scenario.substeps != 1:
            raise ConfigError("substeps", trial.scenario.substeps, "1: the MuJoCo baseline steps once per sample")
        self.trial = trial
        self._model = mujoco.MjModel.from_xml_string(two_legs_mjcf(trial.world.legs, trial.dt))
        self._data = mujoco.MjData(self._model)
        plant, control_state, self._sensor_state = trial.initial_state(params0)
        self._data.qpos[:] = plant[:, :, PLANT_STATE.ix.angle].ravel()
        self._data.qvel[:] = plant[:, :, PLANT_STATE.ix.velocity].ravel()
        self._plant = plant
        self.controller = LokomatController(trial, control_state)
        self._samples = SAMPLES.empty(trial.max_samples)
        self._sample = 0

    def run_stride(self, stride: int, previous: np.ndarray, params: np.ndarray) -> Stride:
        t = self.trial
        model, data = self._model, self._data
        drives, friction, patient = t.world.drives, t.world.friction, t.world.patient
        sigma, noise_table, noise_key = t.sensors.sigma, t.sensors.noise_table, t.sensors.noise_key
        n, blend_n, active, bias = t.stride_inputs(stride, params)
        on = 1.0 if active else 0.0
        self.controller.start_stride(n, blend_n, previous, params)
        rate, ratio = 1.0 / (n * t.dt), n * t.dt / patient[PATIENT.ix.preferred_stride]
        angle, velocity, torque = PLANT_STATE.ix.angle, PLANT_STATE.ix.velocity, SENSOR_STATE.ix.drive_torque
        measured = np.empty((2, 2))
        tau = np.zeros(4)
        motor = np.empty((2, 2))
        arm = np.empty((2, 2))
        act = np.empty((2, 2))
        k = 0
        while not self.controller.heel_strike():
            self._plant[:, :, angle] = data.qpos.reshape(2, 2)
            self._plant[:, :, velocity] = data.qvel.reshape(2, 2)
            sense_angles(self._plant, sigma, noise_table, noise_key[0], self._sample, measured)
            current = self.controller.command({"angle": measured, "drive_torque": self._sensor_state[:, :, torque]})
            for leg in range(2):
                des1, des2, desd1, desd2 = desired_motion(leg_phase(k, n, leg), rate, ratio, t.table, patient)
                hip, knee = 2 * leg, 2 * leg + 1
                act[leg] = patient_torque(des1, des2, desd1, desd2, data.qpos[hip], data.qpos[knee], data.qvel[hip],
                                          data.qvel[knee], patient, t.world.legs[leg])
                act[leg] *= on
                for j in range(2):
                    dof = 2 * leg + j
                    q, qd = data.qpos[dof], data.qvel[dof]
                    # eq. (1b) at the motor side; the rotor's reflected inertia J_m K_T^2 goes to MuJoCo as the
                    # hinge's armature, its velocity torque J_m K_T K_T' q_dot^2 with the applied force
                    k_t, slope = transmission_gain_and_slope(q, drives[j])
                    rotor = drives[j][DRIVE.ix.rotor_inertia]
                    motor[leg, j] = drive_torque(current[leg, j], k_t, qd, drives[j]) - rotor * k_t * slope * qd * qd
                    arm[leg, j] = k_t * drives[j][DRIVE.ix.force_arm]
                    tau[dof] = motor[leg, j] + act[leg, j] - joint_friction_torque(qd, friction[j])
                    model.dof_armature[dof] = rotor * k_t * k_t
            data.qfrc_applied[:] = tau
            mujoco.mj_step(model, data)
            row = self._samples[k]
            for leg in range(2):
                draws = noise_draws(noise_table, noise_key[0], self._sample, leg)
                for j in range(2):
                    dof = 2 * leg + j
                    tau_bs = motor[leg, j] - model.dof_armature[dof] * data.qacc[dof]  # what the force sensor sees
                    self._sensor_state[leg, j, torque] = measured_torque(tau_bs, arm[leg, j],
                                                                         sigma[SENSOR_NOISE.ix.force], bias[leg, j],
                                                                         draws[2 + j])
                    row[ANGLE[leg][j]] = measured[leg, j]
                    row[REFERENCE[leg][j]] = self.controller.reference[leg, j]
                    row[ACTIVE_TORQUE[leg][j]] = act[leg, j]
                    row[MEASURED_TORQUE[leg][j]] = self._sensor_state[leg, j, torque]
            self._sample += 1
            k += 1
        return Stride(k * t.dt, samples=self._samples[:k])
