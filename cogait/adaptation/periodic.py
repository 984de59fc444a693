"""Periodic solutions over one stride of the joint-space mass-spring-damper the laws reason with.

Both the impedance law's deviation (eq. 18) and the direct law's closed-loop acceleration solve
(K + D s + M s^2) e = tau for a stride-periodic tau, one harmonic at a time. The discrete Fourier
transform of m samples and its inverse are matrices that depend on m alone; they are built once per
stride length (from numpy's FFT of unit vectors) and cached, so each stride costs three small
matrix products and no FFT set-up.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def periodic_response(tau: np.ndarray, duration_s: float, stiffness: np.ndarray, damping: np.ndarray,
                      inertia: np.ndarray | None = None, derivative: int = 0,
                      harmonics: int | None = None) -> np.ndarray:
    """s^derivative (K + D s + M s^2)^-1 tau, periodic over ``duration_s`` [s], per joint (m, 2).

    ``tau`` [N m] is sampled evenly over the stride; K [N m/rad], D [N m s/rad], M [kg m^2] per joint
    (M left out is zero). ``harmonics`` keeps only the first harmonics of tau (None keeps all).
    """
    m = tau.shape[0]
    forward, back_re, back_im = _transforms(m, m // 2 if harmonics is None else min(harmonics, m // 2))
    omega = (2.0 * np.pi / duration_s) * np.arange(forward.shape[0])[:, None]  # [rad/s]
    response = stiffness[None, :] + 1j * omega * damping[None, :]
    if inertia is not None:
        response = response - omega**2 * inertia[None, :]
    spectrum = (1j * omega) ** derivative * (forward @ tau) / response
    return back_re @ spectrum.real + back_im @ spectrum.imag


@lru_cache(maxsize=32)
def _transforms(m: int, harmonics: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rfft rows 0..harmonics (h+1, m) complex; irfft of unit real and imaginary spectra (m, h+1) each)."""
    forward = np.fft.rfft(np.eye(m), axis=0)[:harmonics + 1]
    unit = np.eye(m // 2 + 1)[:, :harmonics + 1]
    back_re = np.fft.irfft(unit, n=m, axis=0)
    back_im = np.fft.irfft(1j * unit, n=m, axis=0)
    for a in (forward, back_re, back_im):
        a.flags.writeable = False
    return forward, back_re, back_im
