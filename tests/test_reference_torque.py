"""Reference profiles and model torques along an eq.-(5) reference (cogait.adaptation.jezernik2004.reference_torque)."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.reference_torque import (
    contact_torque,
    held_reference,
    joint_torque_profile,
    model_torque,
    reference_profile,
    torque_profile,
)
from cogait.body.anthropometry import Person, leg_segments, seed_rule_leg_segments
from cogait.body.segments import LegSegments, Segment
from cogait.gait.nominal import NominalGait
from cogait.gait.phase_table import phase_table_of
from cogait.models import two_link as tl

GAIT = NominalGait()
TABLE = phase_table_of(GAIT)
PERIOD = GAIT.stride_period_s
TIMES = np.linspace(0.0, 2.4, 49)
TABLE_RTOL = 1e-5  # the phase table's interpolation error relative to each quantity's range

_ORTHOSIS = LegSegments(Segment(4.5, 0.43, 0.20, 0.08), Segment(2.5, 0.43, 0.20, 0.04))
MODELS = {
    "winter_75kg": leg_segments(Person()).pack(),
    "seed_rule_plus_orthosis": seed_rule_leg_segments(Person(80.0, 1.80)).combined_with(_ORTHOSIS).pack(),
}
PARAMS = {
    "nominal": np.array([1.0, 1.0, 0.0, 1.0, 1.0, 0.0]),
    "adapted": np.array([1.2, 0.9, 0.08, 0.85, 1.15, -0.05]),
    "slow_small": np.array([0.6, 1.6, -0.15, 0.7, 1.3, 0.2]),
}
models = pytest.mark.parametrize("model", list(MODELS.values()), ids=list(MODELS))
dynamics = pytest.mark.parametrize("dynamic", [1.0, 0.0], ids=["dynamic", "quasi_static"])
params = pytest.mark.parametrize("p", list(PARAMS.values()), ids=list(PARAMS))


def _torque(p, model, dynamic=1.0):
    m = TIMES.shape[0]
    tau, jac = np.zeros((m, 2)), np.zeros((m, 2, 6))
    torque_profile(TIMES, p, TABLE, PERIOD, model, dynamic, tau, jac)
    return tau, jac


def _reference(p):
    m = TIMES.shape[0]
    q, q_jac, qdd, qdd_jac = np.zeros((m, 2)), np.zeros((m, 2, 6)), np.zeros((m, 2)), np.zeros((m, 2, 6))
    reference_profile(TIMES, p, TABLE, PERIOD, q, q_jac, qdd, qdd_jac)
    return q, q_jac, qdd, qdd_jac


def _exact_torque(p, model, dynamic=1.0):
    """M qdd + C qd + G (dynamic 1) or G (dynamic 0) along the exact eq. (5) reference, from numpy."""
    q, qd, qdd = _reference_states(p)
    qd, qdd = dynamic * qd, dynamic * qdd
    return np.array([tl.mass_matrix(q[k], model) @ qdd[k] + tl.coriolis_matrix(q[k], qd[k], model) @ qd[k]
                     + np.array(tl.gravity_vector(q[k, 0], q[k, 1], model)) for k in range(len(TIMES))])


def _reference_states(p):
    """q, qd, qdd of eq. (5) from NominalGait.derivatives and the chain rule (independent of the kernels)."""
    q, qd, qdd = np.zeros((len(TIMES), 2)), np.zeros((len(TIMES), 2)), np.zeros((len(TIMES), 2))
    for j in range(2):
        a, c, d = p[3 * j:3 * j + 3]
        f, df, d2f = GAIT.derivatives(TIMES / c)
        q[:, j] = a * f[:, j] + d
        qd[:, j] = a * df[:, j] / c
        qdd[:, j] = a * d2f[:, j] / c**2
    return q, qd, qdd


@models
@params
def test_torque_is_inverse_dynamics_at_reference_states(model, p):
    """torque_profile's tau (dynamic = 1) is M qdd + C qd + G at the exact eq. (5) states, to the phase table's 1e-5."""
    tau, _ = _torque(p, model)
    expected = _exact_torque(p, model)
    np.testing.assert_allclose(tau, expected, rtol=TABLE_RTOL, atol=TABLE_RTOL * np.abs(expected).max())


@models
@params
def test_quasi_static_torque_is_gravity(model, p):
    """torque_profile with dynamic = 0 gives G(q) at the reference angles, whatever the velocities."""
    tau, _ = _torque(p, model, dynamic=0.0)
    q, _, _ = _reference_states(p)
    for k in range(len(TIMES)):
        expected = np.array(tl.gravity_vector(q[k, 0], q[k, 1], model))
        np.testing.assert_allclose(tau[k], expected, rtol=TABLE_RTOL, atol=TABLE_RTOL * (np.abs(expected).max() + 1.0))


@params
def test_reference_profile_states(p):
    """reference_profile's q and qdd equal the eq. (5) reference from NominalGait, to the phase table's 1e-5."""
    q, _, qdd, _ = _reference(p)
    q_ref, _, qdd_ref = _reference_states(p)
    np.testing.assert_allclose(q, q_ref, rtol=TABLE_RTOL, atol=TABLE_RTOL * np.abs(q_ref).max())
    np.testing.assert_allclose(qdd, qdd_ref, rtol=TABLE_RTOL, atol=TABLE_RTOL * np.abs(qdd_ref).max())


@dynamics
@models
@params
@pytest.mark.parametrize("m", range(6), ids=["a1", "c1", "d1", "a2", "c2", "d2"])
def test_torque_jacobian_matches_finite_differences(model, p, m, dynamic):
    """d tau / d p_m of torque_profile equals the central difference of the exact eq. (3) torque (numpy path)."""
    h = 1e-6
    e = np.zeros(6)
    e[m] = h
    tau, jac = _torque(p, model, dynamic)
    fd = (_exact_torque(p + e, model, dynamic) - _exact_torque(p - e, model, dynamic)) / (2 * h)
    scale = np.abs(jac[:, :, m]).max() + np.abs(tau).max() * 1e-3
    np.testing.assert_allclose(jac[:, :, m], fd, rtol=10 * TABLE_RTOL, atol=TABLE_RTOL * scale)


@params
@pytest.mark.parametrize("m", range(6), ids=["a1", "c1", "d1", "a2", "c2", "d2"])
def test_reference_jacobians_match_finite_differences(p, m):
    """dq/dp_m, dqdd/dp_m of reference_profile are central differences of the exact eq. (5); the other joint's are 0."""
    h = 1e-6
    e = np.zeros(6)
    e[m] = h
    q, q_jac, qdd, qdd_jac = _reference(p)
    hi, lo = _reference_states(p + e), _reference_states(p - e)
    fd_q = (hi[0] - lo[0]) / (2 * h)
    fd_qdd = (hi[2] - lo[2]) / (2 * h)
    np.testing.assert_allclose(q_jac[:, :, m], fd_q, rtol=10 * TABLE_RTOL, atol=TABLE_RTOL * np.abs(fd_q).max())
    np.testing.assert_allclose(qdd_jac[:, :, m], fd_qdd, rtol=10 * TABLE_RTOL, atol=TABLE_RTOL * np.abs(qdd).max())
    other = 1 - m // 3
    np.testing.assert_array_equal(q_jac[:, other, m], 0.0)
    np.testing.assert_array_equal(qdd_jac[:, other, m], 0.0)


def test_profiles_overwrite_output_buffers():
    """The kernels fully overwrite their output arrays (stale values in the buffers do not leak through)."""
    p = PARAMS["adapted"]
    model = MODELS["winter_75kg"]
    m = TIMES.shape[0]
    tau, jac = np.full((m, 2), np.nan), np.full((m, 2, 6), np.nan)
    torque_profile(TIMES, p, TABLE, PERIOD, model, 1.0, tau, jac)
    ref_tau, ref_jac = _torque(p, model)
    np.testing.assert_array_equal(tau, ref_tau)
    np.testing.assert_array_equal(jac, ref_jac)
    bufs = [np.full((m, 2), np.nan), np.full((m, 2, 6), np.nan), np.full((m, 2), np.nan),
            np.full((m, 2, 6), np.nan)]
    reference_profile(TIMES, p, TABLE, PERIOD, *bufs)
    for got, want in zip(bufs, _reference(p), strict=True):
        np.testing.assert_array_equal(got, want)


@models
@dynamics
@params
def test_model_torque_is_torque_profiles_torque(model, dynamic, p):
    """model_torque (no Jacobian) gives torque_profile's tau to rounding: the same eq.-(3) torque on the reference."""
    np.testing.assert_allclose(model_torque(TIMES, p, TABLE, PERIOD, model, dynamic), _torque(p, model, dynamic)[0],
                               rtol=1e-13, atol=1e-12)


HOLD = np.array([1.1, 0.95, 0.05, 0.9, 1.05, -0.03])


@models
@dynamics
@pytest.mark.parametrize("p", [PARAMS["adapted"], np.array([1.1, 0.95, -0.02, 0.9, 1.05, 0.04])],
                         ids=["all_moved", "offsets_only"])
def test_joint_torque_profile_holds_the_other_joint(model, dynamic, p):
    """Joint i's torque and Jacobian columns are torque_profile's with joint i from p and the other from hold
    (held references reused, or shifted when only the offsets moved)."""
    m = TIMES.shape[0]
    tau, jac = np.empty((m, 2)), np.empty((m, 2, 6))
    joint_torque_profile(TIMES, p, HOLD, held_reference(TIMES, HOLD, TABLE, PERIOD), TABLE, PERIOD, model, dynamic,
                         tau, jac)
    hip_tau, hip_jac = _torque(np.concatenate([p[:3], HOLD[3:]]), model, dynamic)
    knee_tau, knee_jac = _torque(np.concatenate([HOLD[:3], p[3:]]), model, dynamic)
    np.testing.assert_allclose(tau[:, 0], hip_tau[:, 0], rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(tau[:, 1], knee_tau[:, 1], rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(jac[:, 0, :3], hip_jac[:, 0, :3], rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(jac[:, 1, 3:], knee_jac[:, 1, 3:], rtol=1e-12, atol=1e-11)
    assert not jac[:, 0, 3:].any() and not jac[:, 1, :3].any()


@models
@params
def test_contact_torque_is_virtual_work_of_the_ankle_force(model, p):
    """contact_torque is F . d(ankle)/dq along the reference: central differences of the ankle position (numpy)."""
    rng = np.random.default_rng(3)
    force = rng.normal(0.0, 300.0, size=(TIMES.shape[0], 2))
    got = contact_torque(TIMES, p, TABLE, PERIOD, model, force)
    q, _, _ = _reference_states(p)
    l1, l2 = model[tl.L1], model[tl.L2]

    def ankle(q1, q2):
        return np.stack([l1 * np.sin(q1) + l2 * np.sin(q1 - q2), -l1 * np.cos(q1) - l2 * np.cos(q1 - q2)], axis=-1)

    h = 1e-6
    for j, step in enumerate((np.array([h, 0.0]), np.array([0.0, h]))):
        d_ankle = (ankle(*(q + step).T) - ankle(*(q - step).T)) / (2.0 * h)
        want = np.sum(d_ankle * force, axis=1)
        np.testing.assert_allclose(got[:, j], want, atol=1e-6 * np.abs(force).max() + TABLE_RTOL * 1e3)


