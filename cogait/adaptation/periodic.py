"""Periodic solutions over one stride of the joint-space mass-spring-damper the laws reason with.

Both the impedance law's deviation (eq. 18) and the direct law's closed-loop acceleration solve
(K + D s + M s^2) e = tau for a stride-periodic tau, one harmonic at a time. The discrete Fourier
transform of m samples and its inverse are matrices that depend on m alone; they are built once per
stride length (from numpy's FFT of unit vectors) and cached, and a numba loop applies them and the
per-harmonic response, so a stride pays no FFT set-up and no chain of small numpy calls.
"""

from __future__ import annotations

from functools import lru_cache

import numba
import numpy as np


def periodic_response(tau: np.ndarray, duration_s: float, stiffness: np.ndarray, damping: np.ndarray,
                      inertia: np.ndarray | None = None, derivative: int = 0,
                      harmonics: int | None = None) -> np.ndarray:
    """s^derivative (K + D s + M s^2)^-1 tau, periodic over ``duration_s`` [s], per joint (m, 2).

    ``tau`` [N m] is sampled evenly over the stride; K [N m/rad], D [N m s/rad], M [kg m^2] per joint
    (M left out is zero). ``harmonics`` keeps only the first harmonics of tau (None keeps all).
    """
    m = tau.shape[0]
    transforms = dft_matrices(m, m // 2 if harmonics is None else min(harmonics, m // 2))
    mass = np.zeros(tau.shape[1]) if inertia is None else np.asarray(inertia, dtype=np.float64)
    out = np.empty((m, tau.shape[1]))
    harmonic_response(np.ascontiguousarray(tau, dtype=np.float64), 2.0 * np.pi / duration_s,
           np.asarray(stiffness, dtype=np.float64), np.asarray(damping, dtype=np.float64), mass, derivative,
           *transforms, out)
    return out


@numba.njit(cache=True, nogil=True)
def harmonic_response(tau, omega1, stiffness, damping, inertia, derivative, fwd_re, fwd_im, back_re, back_im, out):
    """out = back(Y) with Y_k = (i w_k)^derivative X_k / (K + i w_k D - w_k^2 M), X = fwd tau, per joint."""
    m = tau.shape[0]
    for j in range(tau.shape[1]):
        for n in range(m):
            out[n, j] = 0.0
        for k in range(fwd_re.shape[0]):
            x_re = 0.0
            x_im = 0.0
            for n in range(m):
                x_re += fwd_re[k, n] * tau[n, j]
                x_im += fwd_im[k, n] * tau[n, j]
            w = k * omega1
            x = complex(x_re, x_im) / complex(stiffness[j] - w * w * inertia[j], w * damping[j])
            for _ in range(derivative):
                x *= 1j * w
            for n in range(m):
                out[n, j] += back_re[n, k] * x.real + back_im[n, k] * x.imag


@lru_cache(maxsize=32)
def dft_matrices(m: int, harmonics: int) -> tuple[np.ndarray, ...]:
    """rfft rows 0..harmonics as real and imaginary (h+1, m) parts; irfft of unit real and imaginary
    spectra (m, h+1) each."""
    forward = np.fft.rfft(np.eye(m), axis=0)[:harmonics + 1]
    unit = np.eye(m // 2 + 1)[:, :harmonics + 1]
    out = (np.ascontiguousarray(forward.real), np.ascontiguousarray(forward.imag),
           np.fft.irfft(unit, n=m, axis=0), np.fft.irfft(1j * unit, n=m, axis=0))
    for a in out:
        a.flags.writeable = False
    return out
