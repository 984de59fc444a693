"""The synthesised H-infinity feedback checked by simulation: the closed loop's L2 gain ||z||_2 / ||w||_2 of the
synthesis's own channel (eqs. 13-16, from x(0) = 0) along a step, which the certificate says is at most gamma.

The plant is the seven-link chain rooted at the stance heel (its foot's roll prescribed by the pattern), driven at
its six joints by the computed torque of section III with eq. (18) inside:

    tau = M_hat (q_ddot^d + u) + C_hat(q, q_dot) q_dot^d + G_hat,    u = F(rho(x)) x,

M_hat, C_hat, G_hat the controller's model, the plant's own M, C, G scaled by a mass error. w is what the error
dynamics see beyond the LPV model, w = q~_ddot + N_lpv(rho) q~_dot - u (the disturbance torques, the mass error
and the part of N off the scheduling directions), so ||z|| <= gamma ||w|| is the claim as certified, provided rho
stayed in its box and within its rate bounds (both reported: the bounds v came from the reference, not from the
disturbed loop). The certificate is for a continuous u; here the command is held over each 1 ms period, and the
norms are sums over the periods. RK4 at the loop's rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogait.devices.exoskeleton.joints import ACTUATED, GaitJoints
from cogait.devices.exoskeleton.tracking_lpv import TrackingController
from cogait.errors import check_positive, check_range
from cogait.models.planar_chain import (
    CHAIN_LINK,
    bias_forces,
    coriolis_matrix,
    gravity_vector,
    inverse_dynamics_along,
    mass_matrix,
)
from cogait.units import GRAVITY_M_S2


@dataclass(frozen=True)
class Disturbance:
    """The seed's external disturbance (section VI, "normal and sine functions", after its ref. [9], whose numbers
    it does not print): on each driven joint a normal torque of sd ``normal_share`` of that joint's peak torque in
    the step, held for ``hold_s``, plus a sine of ``sine_share`` of it at ``sine_hz``, over the first
    ``until_share`` of the step (its "initial part"). Shares, not newtons: the stance ankle carries 365 N m at its
    peak and the swing ankle 2 N m, so one torque for all would be nothing to one and a kick to the other."""

    normal_share: float = 0.05
    sine_share: float = 0.1
    sine_hz: float = 2.0
    hold_s: float = 0.01
    until_share: float = 0.3
    seed: int = 0

    def __post_init__(self):
        check_range("normal_share", self.normal_share, 0.0, 10.0)
        check_range("sine_share", self.sine_share, 0.0, 10.0)
        check_positive("sine_hz", self.sine_hz, "Hz")
        check_range("hold_s", self.hold_s, 1e-3, 10.0, "s")
        check_range("until_share", self.until_share, 0.0, 1.0)
        check_range("seed", self.seed, 0, 2 ** 32 - 1)

    def torques(self, t: np.ndarray, step_s: float, peak_nm: np.ndarray) -> np.ndarray:
        """The torques (n, 6) [N m] at times ``t`` for joints whose peak torques are ``peak_nm`` (6,)."""
        rng = np.random.default_rng(self.seed)
        held = rng.standard_normal((int(t[-1] / self.hold_s) + 2, 6))[(t / self.hold_s).astype(int)]
        out = self.normal_share * held + self.sine_share * np.sin(2.0 * np.pi * self.sine_hz * t)[:, None]
        return out * peak_nm * (t < self.until_share * step_s)[:, None]


def peak_torques(ref: GaitJoints, links: np.ndarray) -> np.ndarray:
    """The driven joints' largest |torque| [N m] (6,) over the reference (its inverse dynamics)."""
    tau = inverse_dynamics_along(ref.q, ref.qd, ref.qdd, links, ref.root, GRAVITY_M_S2)
    return np.abs(tau[:, ACTUATED]).max(axis=0)


@dataclass(frozen=True)
class GainCheck:
    """One simulated step: ||z||_2 / ||w||_2, both norms, the tracking error's RMS [rad] and largest [rad], the
    largest |rho_i| met (<= 1: inside the certified box), the largest |rho_dot_i| / v_i met (<= 1: within the
    certified rates), and the joint angles (loop periods, 7) [rad] walked."""

    gain: float
    z_norm: float
    w_norm: float
    tracking_rms_rad: float
    tracking_max_rad: float
    rho_max: float
    rho_rate_max: float
    q: np.ndarray


def scaled_links(links: np.ndarray, mass_scale: float) -> np.ndarray:
    """The chain with every mass and inertia scaled by ``mass_scale`` (a patient heavier or lighter than modelled)."""
    out = links.copy()
    out[:, CHAIN_LINK.ix.mass] *= mass_scale
    out[:, CHAIN_LINK.ix.inertia] *= mass_scale
    return out


def simulate_step(controller: TrackingController, links: np.ndarray, ref: GaitJoints, torque: np.ndarray | None = None,
                  acceleration: np.ndarray | None = None, mass_scale: float = 1.0) -> GainCheck:
    """The closed loop over ``ref`` (sampled at twice the loop's rate: RK4's half steps) under disturbance torques
    ``torque`` (n_loop, 6) [N m] or accelerations ``acceleration`` (n_loop, 6) [rad/s^2] (applied as M times them),
    on the plant of ``links`` with masses scaled by ``mass_scale``."""
    plant_links = scaled_links(links, mass_scale)
    h = 2.0 * (ref.t[1] - ref.t[0])
    steps = (len(ref.t) - 1) // 2
    q, qd = ref.q[0].copy(), ref.qd[0].copy()
    walked = np.empty((steps, 7))
    z_sq = w_sq = err_sq = 0.0
    err_max = rho_max = rate_max = 0.0
    last_rho = None
    for k in range(steps):
        i = 2 * k
        walked[k] = q
        q_ref, qd_ref, qdd_ref = ref.q[i], ref.qd[i], ref.qdd[i]
        rho = controller.rho(q, qd, links)
        rho_max = max(rho_max, float(np.abs(rho).max()))
        if last_rho is not None:
            rate_max = max(rate_max, float(np.max(np.abs(rho - last_rho) / h / controller.sched.rate)))
        last_rho = rho
        x = controller.error_state(q, qd, q_ref, qd_ref)
        u = controller.feedback(rho, x)
        m_hat = mass_matrix(q, links)
        c_hat = coriolis_matrix(q, qd, links)
        # the seven joints' torques, the stance foot's row unused (its angle is prescribed)
        accel = qdd_ref.copy()
        accel[ACTUATED] += u
        tau = m_hat @ accel + c_hat @ qd_ref + gravity_vector(q, links, GRAVITY_M_S2)
        tau_d = np.zeros(7)
        if torque is not None:
            tau_d[ACTUATED] = torque[k]
        if acceleration is not None:
            tau_d[ACTUATED] += mass_matrix(q, plant_links)[ACTUATED, ACTUATED] @ acceleration[k]

        def driven(qs, qds, j, tau=tau, tau_d=tau_d):
            """q_ddot of the driven joints with the root's prescribed at reference sample j."""
            qs, qds = qs.copy(), qds.copy()
            qs[0], qds[0] = ref.q[j, 0], ref.qd[j, 0]
            m = mass_matrix(qs, plant_links)
            rhs = tau + tau_d - bias_forces(qs, qds, plant_links, GRAVITY_M_S2) - m[:, 0] * ref.qdd[j, 0]
            return np.linalg.solve(m[ACTUATED, ACTUATED], rhs[ACTUATED])

        acc = driven(q, qd, i)
        # what the error dynamics saw beyond the LPV model (module docstring)
        n_lpv = controller.sched.n_at(np.clip(rho, -1.0, 1.0))
        w = (acc - qdd_ref[ACTUATED]) + n_lpv @ (qd[ACTUATED] - qd_ref[ACTUATED]) - u
        z = np.concatenate([controller.plant.c1 @ x, u])
        z_sq += float(z @ z) * h
        w_sq += float(w @ w) * h
        err = q[ACTUATED] - q_ref[ACTUATED]
        err_sq += float(err @ err) / 6.0
        err_max = max(err_max, float(np.abs(err).max()))
        q, qd = _rk4(driven, q, qd, acc, i, h)
        q[0], qd[0] = ref.q[i + 2, 0], ref.qd[i + 2, 0]  # the root's roll, as prescribed
    return GainCheck(float(np.sqrt(z_sq / w_sq)) if w_sq > 0 else 0.0, float(np.sqrt(z_sq)), float(np.sqrt(w_sq)),
                     float(np.sqrt(err_sq / steps)), err_max, rho_max, rate_max, walked)


def _rk4(driven, q, qd, acc, i, h):
    """One RK4 step of the driven joints from reference sample i to i + 2 (the root's angle follows the
    reference)."""
    def lift(dq, dqd):
        qs, qds = q.copy(), qd.copy()
        qs[ACTUATED] += dq
        qds[ACTUATED] += dqd
        return qs, qds

    k1v, k1a = qd[ACTUATED], acc
    qs, qds = lift(0.5 * h * k1v, 0.5 * h * k1a)
    k2v, k2a = qds[ACTUATED], driven(qs, qds, i + 1)
    qs, qds = lift(0.5 * h * k2v, 0.5 * h * k2a)
    k3v, k3a = qds[ACTUATED], driven(qs, qds, i + 1)
    qs, qds = lift(h * k3v, h * k3a)
    k4v, k4a = qds[ACTUATED], driven(qs, qds, i + 2)
    q, qd = lift(h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v), h / 6.0 * (k1a + 2 * k2a + 2 * k3a + k4a))
    return q, qd


def worst_sine(controller: TrackingController, freqs_hz: np.ndarray | None = None) -> tuple[float, np.ndarray, float]:
    """The frequency [Hz], input direction (6,) and gain of the largest singular value of the closed loop's
    w -> z response frozen at rho = 0, over ``freqs_hz``: the sine that the loop amplifies most."""
    plant = controller.plant
    freqs_hz = np.geomspace(0.05, 50.0, 121) if freqs_hz is None else freqs_hz
    f = controller.synthesis.gain_at(plant, np.zeros(plant.parameters))
    a_cl = plant.a_at(np.zeros(plant.parameters)) + plant.b2 @ f
    c_cl = np.vstack([plant.c1, f])
    best = (0.0, None, -1.0)
    n = plant.states
    for hz in freqs_hz:
        response = c_cl @ np.linalg.solve(2j * np.pi * hz * np.eye(n) - a_cl, plant.b1)
        _, s, vh = np.linalg.svd(response)
        if s[0] > best[2]:
            best = (float(hz), np.real(vh[0].conj() * np.exp(-1j * np.angle(vh[0].conj()[np.argmax(np.abs(vh[0]))]))),
                    float(s[0]))
    return best
