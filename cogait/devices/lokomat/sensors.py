"""The Lokomat's sensors, one leg per call: potentiometer angles and the drives' force sensors.

Each reading is the true value plus white noise (1 sigma ``sigma``) drawn by the counter-based generator
of :mod:`cogait.models.noise`: the four draws of leg l at global sample k are the fields of one hash of
counter 2 k + l (hip angle, knee angle, hip force, knee force), so a trial's noise depends on its key and
the sample alone. A force sensor sits in series with its drive's ball screw: it measures the axial force,
which the device reports as a joint torque through the linkage's lever arm K_T(q) lead / 2 pi, so its
noise and bias [N] reach the torque through that arm. It does not see the rotor's inertia torque, which
acts on the motor side.
"""

from __future__ import annotations

import numba

from cogait.models.noise import normal_quad


@numba.njit(cache=True, nogil=True, inline="always")
def noise_draws(noise_table, key, sample, leg):
    """The four standard-normal draws of ``leg`` at global ``sample``: (hip angle, knee angle, hip force, knee
    force)."""
    return normal_quad(noise_table, key, 2 * sample + leg)


@numba.njit(cache=True, nogil=True, inline="always")
def measured_angle(q, sigma, draw):
    """A potentiometer's reading [rad] of the true angle ``q`` [rad] with noise ``sigma`` [rad] times ``draw``."""
    return q + sigma * draw


@numba.njit(cache=True, nogil=True, inline="always")
def measured_torque(drive_torque, lever_arm, sigma, bias, draw):
    """A force sensor's reading as a joint torque [N m]: the drive's leg-side torque [N m] plus the axial
    force's noise (``sigma`` [N] times ``draw``) and ``bias`` [N] through ``lever_arm`` [m]."""
    return drive_torque + lever_arm * (sigma * draw + bias)
