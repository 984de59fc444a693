"""One sample of the simulated Lokomat as the composition of its roles, and a stride of them.

Per sample and leg, in the order the real loop runs: the reference (eq. 5, :mod:`reference`), the angle
sensors (:mod:`sensors`), the controller with its actuator map (:mod:`controller`), then the world moves
on for one control period: the virtual patient's active torque (:mod:`cogait.patient.virtual_patient`),
the treadmill's ankle force (:mod:`cogait.patient.stance_load`), the plant (:mod:`plant`, ``substeps``
steps) and the force sensors, which hold their reading for the next sample's force loop.

:func:`sense_angles`, :func:`control` and :func:`advance` are the three steps; :func:`run_stride` runs
them until the right heel strike, and :class:`cogait.devices.lokomat.device.SimulatedLokomat` calls them
one at a time, as a real-time loop drives a device. Each writes its outputs into arrays it is given and
updates the state arrays (:mod:`channels`) in place:

- ``plant`` (legs, joints, PLANT_STATE), ``control_state`` (legs, joints, CONTROLLER_STATE) and
  ``sensor_state`` (legs, joints, SENSOR_STATE);
- the world: ``legs`` (2, LEG) true orthosis + patient legs, ``drives`` (2 joints, DRIVE), ``friction``
  (2 joints, JOINT_FRICTION), ``patient`` (PATIENT), ``treadmill`` (TREADMILL), ``table`` (the nominal
  gait's phase table, which the patient's desired motion scales);
- the controller: ``gains`` (2 joints, CONTROLLER) and its model ``model_leg``, ``model_drives``,
  ``model_treadmill``;
- the sensors: ``sigma`` (angle [rad], force [N]) noise, the noise ``noise_table`` and the trial's noise ``key``
  (:mod:`cogait.models.noise`), and ``force_bias`` (legs, joints) [N].
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.devices.lokomat.channels import (
    ACTIVE_TORQUE,
    ANGLE,
    MEASURED_TORQUE,
    PLANT_STATE,
    REFERENCE,
    SENSOR_NOISE,
    SENSOR_STATE,
)
from cogait.devices.lokomat.controller import leg_currents
from cogait.devices.lokomat.plant import leg_step
from cogait.devices.lokomat.reference import blend_weights, heel_strike, joint_reference, leg_phase
from cogait.devices.lokomat.sensors import measured_angle, measured_torque, noise_draws
from cogait.patient.stance_load import ground_force
from cogait.patient.virtual_patient import PATIENT, desired_motion, patient_torque

_P = PLANT_STATE.ix
_ANGLE_SD, _FORCE_SD = SENSOR_NOISE.ix.angle, SENSOR_NOISE.ix.force
_TAU = SENSOR_STATE.ix.drive_torque
_PAT = PATIENT.ix


@numba.njit(cache=True, nogil=True, inline="always")
def sense_angles(plant, sigma, noise_table, key, sample, out):
    """The potentiometers' angles (legs, joints) [rad] at global ``sample`` into ``out`` (``key``: the trial's noise
    key, a uint64)."""
    for leg in range(2):
        draws = noise_draws(noise_table, key, sample, leg)
        out[leg, 0] = measured_angle(plant[leg, 0, _P.angle], sigma[_ANGLE_SD], draws[0])
        out[leg, 1] = measured_angle(plant[leg, 1, _P.angle], sigma[_ANGLE_SD], draws[1])


@numba.njit(cache=True, nogil=True, inline="always")
def control(impedance, gains, model_leg, model_drives, model_treadmill, k, n, blend_n, dt, ref_old, ref_new, table,
            q_measured, sensor_state, control_state, current, reference):
    """The controller at sample k of a stride of n samples: motor currents (legs, joints) [A] into ``current`` and
    the reference angles [rad] into ``reference``."""
    rate = 1.0 / (n * dt)  # du/dt [1/s]
    blend = blend_weights(k, blend_n, dt)
    for leg in range(2):
        u = leg_phase(k, n, leg)
        ref1 = joint_reference(u, rate, blend, ref_old, ref_new, table, 0)
        ref2 = joint_reference(u, rate, blend, ref_old, ref_new, table, 1)
        current[leg, 0], current[leg, 1] = leg_currents(
            impedance, gains, model_leg, model_drives, model_treadmill, u, q_measured[leg, 0], q_measured[leg, 1],
            sensor_state[leg, 0, _TAU], sensor_state[leg, 1, _TAU], ref1, ref2, control_state, leg, dt)
        reference[leg, 0] = ref1[0]
        reference[leg, 1] = ref2[0]


@numba.njit(cache=True, nogil=True, inline="always")
def advance(k, n, dt, substeps, active, legs, drives, friction, patient, treadmill, table, sigma, noise_table, key,
            force_bias, sample, current, plant, sensor_state, active_out):
    """The world over one control period from sample k of a stride of n samples, under the motor currents
    ``current`` (legs, joints) [A]: the plant and the force sensors' readings move on, the patient's last active
    torques [N m] go to ``active_out``. ``active`` is 1.0 while the patient acts, else 0.0."""
    rate = 1.0 / (n * dt)
    ratio = n * dt / patient[_PAT.preferred_stride]  # robot stride / the patient's preferred stride
    h = dt / substeps
    for leg in range(2):
        u = leg_phase(k, n, leg)
        des1, des2, desd1, desd2 = desired_motion(u, rate, ratio, table, patient)
        fx, fz = ground_force(u, treadmill)
        q1, q2 = plant[leg, 0, _P.angle], plant[leg, 1, _P.angle]
        qd1, qd2 = plant[leg, 0, _P.velocity], plant[leg, 1, _P.velocity]
        tau1 = tau2 = arm1 = arm2 = act1 = act2 = 0.0
        for sub in range(substeps):
            act1, act2 = patient_torque(des1, des2, desd1, desd2, q1, q2, qd1, qd2, patient, legs[leg])
            act1 *= active
            act2 *= active
            q1, q2, qd1, qd2, t1, t2, a1, a2 = leg_step(h, q1, q2, qd1, qd2, current[leg, 0], current[leg, 1], act1,
                                                        act2, fx, fz, legs[leg], drives[0], drives[1], friction[0],
                                                        friction[1])
            if sub == 0:  # the force sensors sample at the control period's start
                tau1, tau2, arm1, arm2 = t1, t2, a1, a2
        plant[leg, 0, _P.angle], plant[leg, 1, _P.angle] = q1, q2
        plant[leg, 0, _P.velocity], plant[leg, 1, _P.velocity] = qd1, qd2
        draws = noise_draws(noise_table, key, sample, leg)
        sensor_state[leg, 0, _TAU] = measured_torque(tau1, arm1, sigma[_FORCE_SD], force_bias[leg, 0], draws[2])
        sensor_state[leg, 1, _TAU] = measured_torque(tau2, arm2, sigma[_FORCE_SD], force_bias[leg, 1], draws[3])
        active_out[leg, 0] = act1
        active_out[leg, 1] = act2


@numba.njit(cache=True, nogil=True)
def run_stride(impedance, n, max_samples, dt, substeps, blend_n, ref_old, ref_new, table, world, controller, sensors,
               force_bias, active, plant, control_state, sensor_state, k0, samples):
    """Step the composition from the right heel strike until the next one (the reference's phase back at 1) or
    ``max_samples``; returns the samples run. Row k of ``samples`` (max_samples, SAMPLES) gets sample k.

    ``world``, ``controller`` and ``sensors`` are the :mod:`channels`' World, ControllerModel and Sensors;
    ``k0`` is the global index of the stride's first sample.
    """
    legs, drives, friction = world.legs, world.drives, world.friction
    patient, treadmill = world.patient, world.treadmill
    gains, model_leg, model_drives = controller.gains, controller.model_leg, controller.model_drives
    model_treadmill = controller.model_treadmill
    sigma, noise_table, noise_key = sensors.sigma, sensors.noise_table, sensors.noise_key
    q_measured = np.empty((2, 2))
    current = np.empty((2, 2))
    reference = np.empty((2, 2))
    act = np.empty((2, 2))
    on = 1.0 if active else 0.0
    key = noise_key[0]
    k = 0
    while k < max_samples and not heel_strike(k, n):
        sample = k0 + k
        sense_angles(plant, sigma, noise_table, key, sample, q_measured)
        control(impedance, gains, model_leg, model_drives, model_treadmill, k, n, blend_n, dt, ref_old, ref_new, table,
                q_measured, sensor_state, control_state, current, reference)
        advance(k, n, dt, substeps, on, legs, drives, friction, patient, treadmill, table, sigma, noise_table, key,
                force_bias, sample, current, plant, sensor_state, act)
        for leg in range(2):
            for j in range(2):
                samples[k, ANGLE[leg][j]] = q_measured[leg, j]
                samples[k, REFERENCE[leg][j]] = reference[leg, j]
                samples[k, ACTIVE_TORQUE[leg][j]] = act[leg, j]
                samples[k, MEASURED_TORQUE[leg][j]] = sensor_state[leg, j, _TAU]
        k += 1
    return k
