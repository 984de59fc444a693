"""Periodic solutions over one stride of the joint-space mass-spring-damper the laws reason with.

Both the impedance law's deviation (eq. 18) and the direct law's closed-loop acceleration solve
(K + D s + M s^2) e = tau for a stride-periodic tau, one harmonic at a time.
"""

from __future__ import annotations

import numpy as np


def periodic_response(tau: np.ndarray, duration_s: float, stiffness: np.ndarray, damping: np.ndarray,
                      inertia: np.ndarray | None = None, derivative: int = 0,
                      harmonics: int | None = None) -> np.ndarray:
    """s^derivative (K + D s + M s^2)^-1 tau, periodic over ``duration_s`` [s], per joint (m, 2).

    ``tau`` [N m] is sampled evenly over the stride; K [N m/rad], D [N m s/rad], M [kg m^2] per joint
    (M left out is zero). ``harmonics`` keeps only the first harmonics of tau (None keeps all).
    """
    m = tau.shape[0]
    spectrum = np.fft.rfft(tau, axis=0)
    omega = 2.0 * np.pi * np.fft.rfftfreq(m, d=duration_s / m)[:, None]  # [rad/s]
    response = stiffness[None, :] + 1j * omega * damping[None, :]
    if inertia is not None:
        response = response - omega**2 * inertia[None, :]
    if harmonics is not None:
        spectrum[harmonics + 1:] = 0.0
    return np.fft.irfft((1j * omega) ** derivative * spectrum / response, n=m, axis=0)
