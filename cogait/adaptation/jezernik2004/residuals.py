"""Residuals and Jacobians of the three adaptation functionals, for the optimisers.

All three fit the trajectory parameters p = (a1, c1, d1, a2, c2, d2) of eq. (5) on the sample times of
one stride; each joint uses its own c during the fit (c1 and c2 are coupled afterwards, section II-C).
Rows are ordered sample-major (row 2k + j is sample k, joint j).

- INVERSE (eq. 6-7): r = w tau_hat - [tau(p) - tau(p_old)], tau the PAT+ORT inverse dynamics.
- DIRECT (eq. 12-13 for a, c; eq. 6 for d): acceleration rows r = q_ddot(p) - q_ddot_new act on a and
  c only; torque rows as INVERSE, evaluated with a and c held at their old values, act on d only (the
  accelerations carry no information on d). Each block is divided by a scale so the cost is
  dimensionless, and the two blocks are independent problems sharing one optimiser run.
- IMPEDANCE (eq. 19-20): r = q(p) - q_REF,NEW.

``options`` = [dynamic, coupled]: dynamic 1.0 keeps the whole inverse dynamics in the torque rows,
0.0 its quasi-static part; coupled 0.0 lets each joint's torque row see only its own parameters
change (the other joint held at ``hold``, the current parameters). ``target`` holds the fixed part
of each residual and ``base`` the profile at p_old (see the laws).
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.adaptation.jezernik2004.parameterisation import A_INDEX, C_INDEX, D_INDEX, reference_with_jacobian_table
from cogait.adaptation.jezernik2004.reference_torque import (
    HELD_TERMS,
    held_reference,
    joint_torque_profile,
    reference_profile,
    torque_profile,
)

INVERSE = 0
DIRECT = 1
IMPEDANCE = 2
_AC_COLUMNS = (A_INDEX[0], C_INDEX[0], A_INDEX[1], C_INDEX[1])  # the direct law's acceleration rows fit a and c


@numba.njit(cache=True, nogil=True)
def n_rows(algorithm, m):
    """Number of residual rows for ``m`` samples."""
    return 4 * m if algorithm == DIRECT else 2 * m


@numba.njit(cache=True, nogil=True)
def held_residual_terms(algorithm, times, hold, table, period, options):
    """What :func:`evaluate` reuses over one fit with parameters ``hold`` held: the held references of the
    per-joint torque model (:func:`held_reference`), or nothing (shape (0, 2, HELD_TERMS)) where no
    residual uses them."""
    if algorithm == IMPEDANCE or options[1] != 0.0:
        return np.empty((0, 2, HELD_TERMS))
    return held_reference(times, hold, table, period)


@numba.njit(cache=True, nogil=True)
def evaluate(algorithm, p, times, target, base, scale, table, period, model, options, hold, held, r, jac):
    """Fill the residual ``r`` and Jacobian ``jac`` (rows, 6) at ``p``; ``held`` is :func:`held_residual_terms`
    at ``hold``."""
    m = times.shape[0]
    jac[:, :] = 0.0
    if algorithm == IMPEDANCE:
        # the angles alone, straight into the rows (each joint's row has its own three columns)
        for k in range(m):
            for j in range(2):
                ref = reference_with_jacobian_table(times[k], p[A_INDEX[j]], p[C_INDEX[j]], p[D_INDEX[j]], table, j,
                                                    period)
                row = 2 * k + j
                r[row] = ref[0] - target[k, j]
                jac[row, A_INDEX[j]] = ref[3]
                jac[row, C_INDEX[j]] = ref[4]
                jac[row, D_INDEX[j]] = 1.0
        return
    tau = np.empty((m, 2))
    tau_jac = np.empty((m, 2, 6))
    p_tau = p
    if algorithm == DIRECT:  # eq. (6) over the offsets alone: a and c stay at their old values
        p_tau = hold.copy()
        p_tau[D_INDEX[0]] = p[D_INDEX[0]]
        p_tau[D_INDEX[1]] = p[D_INDEX[1]]
    if options[1] != 0.0:
        torque_profile(times, p_tau, table, period, model, options[0], tau, tau_jac)
    else:
        joint_torque_profile(times, p_tau, hold, held, table, period, model, options[0], tau, tau_jac)
    if algorithm == INVERSE:
        for k in range(m):
            for j in range(2):
                r[2 * k + j] = target[k, j] - (tau[k, j] - base[k, j])
                for col in range(6):
                    jac[2 * k + j, col] = -tau_jac[k, j, col]
        return
    # DIRECT: acceleration rows (a, c columns), then torque rows (d columns)
    q = np.empty((m, 2))
    q_jac = np.empty((m, 2, 6))
    qdd = np.empty((m, 2))
    qdd_jac = np.empty((m, 2, 6))
    reference_profile(times, p, table, period, q, q_jac, qdd, qdd_jac)
    acc_scale = 1.0 / scale[0]
    torque_scale = 1.0 / scale[1]
    for k in range(m):
        for j in range(2):
            row = 2 * k + j
            r[row] = (qdd[k, j] - target[k, j]) * acc_scale
            for col in _AC_COLUMNS:
                jac[row, col] = qdd_jac[k, j, col] * acc_scale
            row2 = 2 * m + row
            r[row2] = (target[k, 2 + j] - (tau[k, j] - base[k, 2 + j])) * torque_scale
            for col in D_INDEX:
                jac[row2, col] = -tau_jac[k, j, col] * torque_scale


@numba.njit(cache=True, nogil=True, inline="always")
def residual(p, args, r, jac):
    """:func:`evaluate` as the generic optimisers call a residual (:mod:`cogait.adaptation.optim`): ``args`` is
    (algorithm, times, target, base, scale, table, period, model, options, hold, held)."""
    algorithm, times, target, base, scale, table, period, model, options, hold, held = args
    evaluate(algorithm, p, times, target, base, scale, table, period, model, options, hold, held, r, jac)
