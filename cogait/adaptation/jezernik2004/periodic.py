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
    """out = back(Y) with Y_k = (i w_k)^derivative X_k / (K + i w_k D - w_k^2 M), X = fwd tau, per joint (2)."""
    m = tau.shape[0]
    if tau.shape[1] != 2 or out.shape[1] != 2:
        raise ValueError("harmonic_response: tau and out have one column per joint (hip, knee)")
    harmonics = fwd_re.shape[0]
    spectrum = np.empty((harmonics, 4))  # per harmonic: Y re, im of the hip, then of the knee
    for k0 in range(0, harmonics, 2):
        # two harmonics and both joints at once: eight independent sums over the samples, each in the
        # samples' order, instead of one sum after another
        k1 = min(k0 + 1, harmonics - 1)
        a0 = a1 = a2 = a3 = b0 = b1 = b2 = b3 = 0.0
        for n in range(m):
            t0 = tau[n, 0]
            t1 = tau[n, 1]
            a0 += fwd_re[k0, n] * t0
            a1 += fwd_im[k0, n] * t0
            a2 += fwd_re[k0, n] * t1
            a3 += fwd_im[k0, n] * t1
            b0 += fwd_re[k1, n] * t0
            b1 += fwd_im[k1, n] * t0
            b2 += fwd_re[k1, n] * t1
            b3 += fwd_im[k1, n] * t1
        spectrum[k1, 0], spectrum[k1, 1], spectrum[k1, 2], spectrum[k1, 3] = b0, b1, b2, b3
        spectrum[k0, 0], spectrum[k0, 1], spectrum[k0, 2], spectrum[k0, 3] = a0, a1, a2, a3
    for k in range(harmonics):
        w = k * omega1
        for j in range(2):
            # X / (K - w^2 M + i w D) as X conj(z) / |z|^2
            z_re = stiffness[j] - w * w * inertia[j]
            z_im = w * damping[j]
            scale = 1.0 / (z_re * z_re + z_im * z_im)
            x_re, x_im = spectrum[k, 2 * j], spectrum[k, 2 * j + 1]
            y_re = (x_re * z_re + x_im * z_im) * scale
            y_im = (x_im * z_re - x_re * z_im) * scale
            for _ in range(derivative):  # times i w
                y_re, y_im = -w * y_im, w * y_re
            spectrum[k, 2 * j], spectrum[k, 2 * j + 1] = y_re, y_im
    for n in range(m):
        # each output sample sums its harmonics in order, in registers
        hip = 0.0
        knee = 0.0
        for k in range(harmonics):
            hip += back_re[n, k] * spectrum[k, 0] + back_im[n, k] * spectrum[k, 1]
            knee += back_re[n, k] * spectrum[k, 2] + back_im[n, k] * spectrum[k, 3]
        out[n, 0] = hip
        out[n, 1] = knee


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
