"""The exoskeleton's closed-loop walk with MuJoCo as the plant under cogait's controller, stepped from Python (the
Lokomat's benchmark pattern, :mod:`mujoco_baseline`), and ``make bench``'s exoskeleton walk lines.

:class:`MujocoStep` walks one step's control periods the way a Python user of MuJoCo would, with the arguments and
results of the compiled :func:`cogait.devices.exoskeleton.walk_kernel.walk_step`, so that
``walk(request, biped, step_kernel=MujocoStep())`` is the same walk (the same patterns, adaptation, heel strikes and
record) on another plant. Each period a Python loop calls cogait's controller (``walk_kernel.law_torque``, compiled,
called from Python) and then integrates the plant over the period by RK4, as the plant does, each stage's rigid-body
terms from MuJoCo after ``mj_forward``: the mass matrix (``mj_fullM``), the bias C q_dot + G (``qfrc_bias``), and the
rear toe's position, Jacobian (``mj_jacSite``) and J_dot q_dot (``mj_jacDot``). The seven-link chain is written in
MJCF from the packed links, its root body at the stance heel; the rear toe and the swing heel are sites.

The contacts are the plant's, in numpy: the rear foot's holonomic constraints (flat, then on its toe) solved with the
motion, the stance foot's prescribed roll, the releases at a period's start, the crossings refined by the Illinois
method on the same guards (the sites' heights from MuJoCo's kinematics) and the plastic impacts. MuJoCo's own
contacts and constraints are off: its soft contacts are another model, not the plant's rigid ones. The record
(``walk_kernel.record_period``: the ZMP, the support polygon, the torques) is cogait's, from the state MuJoCo
walked.

Run as a script it prints, on this machine, for the seed's walk (six steps, the patient of eq. 22, the seed's
disturbance, the H-infinity law, adaptation on): the compiled loop's and the MuJoCo loop's real-time factors (median
of repeats, after a warm-up walk) and their ratio, the whole walks' (per-step pattern optimisation and adaptation
included), each against its goal (>= 1,000x and >= 200x real time), and the largest joint-angle difference between
the two walks' first steps.
"""

from __future__ import annotations

import statistics
import sys

import mujoco
import numpy as np

from cogait.devices.events import MAX_ITERATIONS, bracket, log_event, narrow, next_fraction
from cogait.devices.exoskeleton.body import table1_biped
from cogait.devices.exoskeleton.channels import CONTACT, PLANT, STEP_RECORD
from cogait.devices.exoskeleton.joints import PHYSICAL_FROM_DRIVEN
from cogait.devices.exoskeleton.plant import (
    _EVENTS_PER_PERIOD,
    _GUARD_DIRECTIONS,
    _GUARD_EVENTS,
    _STRIKE,
    CATCH_BAND_M,
    FOOT_FLAT,
    REAR_FOOT_PATH,
    REAR_HEEL_OFF,
    SWING_FOOT,
    TOE_OFF,
    _crossing,
    patient_torque,
    stance_roll,
)
from cogait.devices.exoskeleton.walk import WalkRequest, walk
from cogait.devices.exoskeleton.walk_kernel import initial_contact, law_torque, record_period
from cogait.models.planar_chain import CHAIN_LINK

_P = PLANT.ix
_C = CONTACT.ix
_R = STEP_RECORD.ix
_L = CHAIN_LINK.ix
_PFD_T = np.ascontiguousarray(PHYSICAL_FROM_DRIVEN.T)
_FOOT_PATH = np.zeros(7)
_FOOT_PATH[list(REAR_FOOT_PATH)] = 1.0

#: issue 20's goals: the closed loop's dynamics and control, and the whole walk, in multiples of real time
GOAL_LOOP_X = 1000.0
GOAL_WALK_X = 200.0


def chain_mjcf(links: np.ndarray, plant: np.ndarray) -> str:
    """The planar chain ``links`` (CHAIN_LINK rows) in MJCF: every joint a hinge about -y (counter-clockwise in x-z,
    as cogait.models.planar_chain turns), a link's frame with -z along it and +x forward, the root body at the
    plant's stance heel, and the swing foot's toe and heel as sites."""
    n = links.shape[0]
    children = {i: [j for j in range(n) if int(links[j, _L.parent]) == i] for i in range(n)}
    sites = {SWING_FOOT: (f'<site name="toe" pos="{float(plant[_P.toe_forward])!r} 0 {-float(plant[_P.toe_along])!r}"/>'
                          f'<site name="heel" pos="{float(plant[_P.heel_forward])!r} 0 '
                          f'{-float(plant[_P.heel_along])!r}"/>')}

    def body(i: int) -> str:
        row = [float(x) for x in links[i]]
        pos = (f"{float(plant[_P.root_x])!r} 0 {float(plant[_P.root_z])!r}" if i == 0
               else f"{row[_L.joint_forward]!r} 0 {-row[_L.joint_along]!r}")
        inertia = row[_L.inertia]
        return (f'<body name="l{i}" pos="{pos}"><joint name="j{i}" type="hinge" axis="0 -1 0"/>'
                f'<inertial pos="{row[_L.com_forward]!r} 0 {-row[_L.com_along]!r}" mass="{row[_L.mass]!r}" '
                f'diaginertia="{inertia!r} {inertia!r} {inertia!r}"/>{sites.get(i, "")}'
                f'{"".join(body(j) for j in children[i])}</body>')

    return (f'<mujoco><option gravity="0 0 {-float(plant[_P.gravity])!r}">'
            f'<flag contact="disable" constraint="disable"/></option>'
            f"<worldbody>{body(0)}</worldbody></mujoco>")


class MujocoStep:
    """A step kernel for :func:`cogait.devices.exoskeleton.walk.walk` with MuJoCo as the plant (module docstring).
    The model is built from the first step's links and foot points, and again whenever they change; each step moves
    its root body to the step's stance heel. A step's first contacts (``walk_kernel.initial_contact``: is the rear
    toe down, is the foot flat) are read from cogait's kinematics, as the compiled step reads them."""

    def __init__(self):
        self.model = None
        self._built_from = None

    def _build(self, links: np.ndarray, plant: np.ndarray) -> None:
        self.model = mujoco.MjModel.from_xml_string(chain_mjcf(links, plant))
        self.data = mujoco.MjData(self.model)
        self.full = np.zeros((7, 7))
        self.jac = np.zeros((3, 7))
        self.jac_dot = np.zeros((3, 7))
        self.toe, self.heel = self.model.site("toe").id, self.model.site("heel").id
        self.foot_body = self.model.body(f"l{SWING_FOOT}").id

    # ---- the plant's terms from MuJoCo ------------------------------------------------------------------------

    def _forward(self, q, qd):
        """MuJoCo's position and velocity passes at (q, q_dot) (kinematics, M, and the bias C q_dot + G, without the
        forward dynamics that mj_forward would add): M and the bias."""
        d = self.data
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_fwdPosition(self.model, d)
        mujoco.mj_fwdVelocity(self.model, d)
        mujoco.mj_fullM(self.model, d, self.full)
        return self.full.copy(), d.qfrc_bias.copy()

    def _constraints(self, q, qd, plant, contact):
        """plant.rear_constraints from MuJoCo's toe (after :meth:`_forward` at (q, q_dot), whose velocity pass
        mj_jacDot needs)."""
        if contact[_C.pinned] <= 0.0:
            return np.zeros((0, 7)), np.zeros(0)
        d, w = self.data, contact[_C.stiffness]
        toe_at = d.site_xpos[self.toe]
        mujoco.mj_jacSite(self.model, d, self.jac, None, self.toe)
        mujoco.mj_jacDot(self.model, d, self.jac_dot, None, toe_at, self.foot_body)
        jac = self.jac[[0, 2]]
        bias = self.jac_dot[[0, 2]] @ qd
        p = np.array([toe_at[0], toe_at[2]])
        goal = -bias - 2.0 * w * (jac @ qd) - w * w * (p - np.array([contact[_C.x], contact[_C.z]]))
        if contact[_C.rear_flat] <= 0.0:
            return jac, goal
        angle = _FOOT_PATH @ q
        return (np.vstack([jac, _FOOT_PATH]),
                np.r_[goal, -2.0 * w * (_FOOT_PATH @ qd) - w * w * (angle - contact[_C.rear_angle])])

    def _acceleration(self, q, qd, tau, target, stiffness, plant, contact):
        """plant.driven_acceleration on MuJoCo's M and bias: (q_ddot, the rear foot's wrench)."""
        m, bias = self._forward(q, qd)
        root_acc = contact[_C.root_acc]
        rhs = tau - bias - m[:, 0] * root_acc
        rhs[1:] += _PFD_T @ patient_torque(q, target, stiffness)
        a = m[1:, 1:]
        out, wrench = np.zeros(7), np.zeros(3)
        out[0] = root_acc
        c, goal = self._constraints(q, qd, plant, contact)
        if c.shape[0]:
            cf = c[:, 1:]
            a_inv_b = np.linalg.solve(a, rhs[1:])
            a_inv_ct = np.linalg.solve(a, cf.T)
            lam = np.linalg.solve(cf @ a_inv_ct, goal - c[:, 0] * root_acc - cf @ a_inv_b)
            out[1:] = a_inv_b + a_inv_ct @ lam
            wrench[:c.shape[0]] = lam
        else:
            out[1:] = np.linalg.solve(a, rhs[1:])
        return out, wrench

    def _rk4(self, q, qd, fraction, dt, tau, target0, slope, stiffness, plant, contact, k1):
        h = fraction * dt
        mid, end = target0 + 0.5 * fraction * slope, target0 + fraction * slope
        q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * k1
        k2, _ = self._acceleration(q2, v2, tau, mid, stiffness, plant, contact)
        q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * k2
        k3, _ = self._acceleration(q3, v3, tau, mid, stiffness, plant, contact)
        q4, v4 = q + h * v3, qd + h * k3
        k4, _ = self._acceleration(q4, v4, tau, end, stiffness, plant, contact)
        return q + h / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4), qd + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def _heights(self, q, plant):
        """The rear toe's and the swing heel's heights above the ground [m], from MuJoCo's kinematics."""
        d = self.data
        d.qpos[:] = q
        mujoco.mj_kinematics(self.model, d)
        z = plant[_P.root_z]
        return d.site_xpos[self.toe][2] - z, d.site_xpos[self.heel][2] - z, d.site_xpos[self.toe][0]

    def _guards(self, q, plant, contact):
        """plant.guards on MuJoCo's sites."""
        out = np.full(3, np.nan)
        toe_z, heel_z, _ = self._heights(q, plant)
        armed = contact[_C.heel_armed] > 0.0
        if contact[_C.pinned] == 0.0 and not armed:
            out[0] = toe_z - (contact[_C.z] - plant[_P.root_z])
        elif contact[_C.pinned] > 0.0 and contact[_C.rear_flat] == 0.0:
            out[1] = _FOOT_PATH @ q - contact[_C.rear_angle]
        if armed:
            out[2] = heel_z - plant[_P.strike_tolerance]
        return out

    def _impact(self, q, qd, plant, contact):
        """plant.contact_impact on MuJoCo's M and the toe's Jacobian."""
        m, _ = self._forward(q, qd)
        rear, _ = self._constraints(q, qd, plant, contact)
        if rear.shape[0] == 0:
            return qd.copy()
        a, ca = m[1:, 1:], rear[:, 1:]
        a_inv_ct = np.linalg.solve(a, ca.T)
        out = qd.copy()
        out[1:] += a_inv_ct @ np.linalg.solve(ca @ a_inv_ct, -(rear @ qd))
        return out

    def _period(self, q, qd, dt, tau, target0, target1, stiffness, plant, contact, log, count, t0, sample, start):
        """plant.period with MuJoCo's terms: (q, q_dot at its end or at the heel strike, the acceleration and wrench
        at its start, the log's count, the heel strike's fraction or -1); ``start`` gets the contacts it began with."""
        acc, force = self._acceleration(q, qd, tau, target0, stiffness, plant, contact)
        if contact[_C.rear_flat] > 0.0 and force[2] > 0.0:
            contact[_C.rear_flat] = 0.0
            count = log_event(log, count, REAR_HEEL_OFF, t0, sample)
            acc, force = self._acceleration(q, qd, tau, target0, stiffness, plant, contact)
        if contact[_C.pinned] > 0.0 and force[1] <= 0.0:
            contact[_C.pinned] = contact[_C.rear_flat] = 0.0
            contact[_C.z] = min(plant[_P.root_z], plant[_P.root_z] + self._heights(q, plant)[0] - CATCH_BAND_M)
            count = log_event(log, count, TOE_OFF, t0, sample)
            acc, force = self._acceleration(q, qd, tau, target0, stiffness, plant, contact)
        start_acc, start_force, k1, done = acc, force, acc, 0.0
        start[:] = contact
        slope = target1 - target0
        for _ in range(_EVENTS_PER_PERIOD):
            span, tgt0 = 1.0 - done, target0 + done * slope
            q1, qd1 = self._rk4(q, qd, span, dt, tau, tgt0, slope, stiffness, plant, contact, k1)
            if contact[_C.heel_armed] == 0.0 and self._heights(q1, plant)[1] > plant[_P.heel_arm]:
                contact[_C.heel_armed] = 1.0
            g0, g1 = self._guards(q, plant, contact), self._guards(q1, plant, contact)
            first, theta = -1, 2.0
            for i in range(3):
                if _crossing(g0[i], g1[i], _GUARD_DIRECTIONS[i]):
                    b = bracket(g0[i], g1[i])
                    th = 1.0
                    for _ in range(MAX_ITERATIONS):
                        th = next_fraction(b)
                        at, _ = self._rk4(q, qd, th * span, dt, tau, tgt0, slope, stiffness, plant, contact, k1)
                        if narrow(b, th, self._guards(at, plant, contact)[i]):
                            break
                    if th < theta:
                        first, theta = i, th
            if first < 0:
                return q1, qd1, start_acc, start_force, count, -1.0
            qt, qdt = self._rk4(q, qd, theta * span, dt, tau, tgt0, slope, stiffness, plant, contact, k1)
            done += theta * span
            count = log_event(log, count, _GUARD_EVENTS[first], t0 + done * dt, sample)
            if first == _STRIKE:
                return qt, qdt, start_acc, start_force, count, done
            if first == 0:  # the rear toe comes down: pinned where it landed
                contact[_C.pinned], contact[_C.x], contact[_C.z] = 1.0, self._heights(qt, plant)[2], plant[_P.root_z]
            else:
                contact[_C.rear_flat] = 1.0
            q, qd = qt, self._impact(qt, qdt, plant, contact)
            k1, _ = self._acceleration(q, qd, tau, target0 + done * slope, stiffness, plant, contact)
        return q, qd, start_acc, start_force, count, -1.0

    # ---- the step: walk_kernel.walk_step's loop, from Python ---------------------------------------------------

    def __call__(self, q0, qd0, periods, dt, ref_q, ref_qd, ref_qdd, target, stiffness, disturbance, plant_links,
                 model_links, plant, law, mean, directions, centre, half, xs, b2, c2, record, log, count, time0):
        built_from = plant_links.tobytes() + plant[[_P.toe_along, _P.toe_forward, _P.heel_along,
                                                   _P.heel_forward]].tobytes()
        if built_from != self._built_from:  # another walk's chain (a mass error) or feet
            self._build(plant_links, plant)
            self._built_from = built_from
        self.model.body_pos[1] = (plant[_P.root_x], 0.0, plant[_P.root_z])
        gravity = plant[_P.gravity]
        root = np.array([plant[_P.root_x], plant[_P.root_z]])
        q, qd = q0.copy(), qd0.copy()
        contact = initial_contact(q, plant_links, root, plant)
        start = contact.copy()
        margin_was = 1.0
        for k in range(periods):
            i = 2 * k
            q[0], qd[0], contact[_C.root_acc] = stance_roll(k * dt, q0[0], qd0[0], plant[_P.roll])
            if (k - 1) * dt < plant[_P.roll] <= k * dt:
                count = log_event(log, count, FOOT_FLAT, time0 + plant[_P.roll], k)
            tau = law_torque(q, qd, ref_q[i], ref_qd[i], ref_qdd[i], model_links, gravity, root, plant, contact, law,
                             mean, directions, centre, half, xs, b2, c2)
            tau[1:] += disturbance[k]
            q_new, qd_new, acc, force, count, struck = self._period(q, qd, dt, tau, target[i], target[i + 2],
                                                                    stiffness, plant, contact, log, count,
                                                                    time0 + k * dt, k, start)
            count, margin_was = record_period(record[k], k, dt, q, qd, acc, tau, disturbance[k], target[i],
                                              stiffness, ref_q[i], force, plant_links, root, plant, start, gravity,
                                              log, count, time0, margin_was)
            q, qd = q_new, qd_new
            if struck >= 0.0:
                return q, qd, k + 1, struck, count
        return q, qd, periods, 1.0, count


def seed_walk() -> WalkRequest:
    """The benchmark's walk: six steps from the nominal 0.5/0.9 under the seed's patient 0.54/0.86 and disturbance,
    the H-infinity law, adaptation on."""
    return WalkRequest(steps=6, patient=(0.54, 0.86))


def _timed(step_kernel_factory, repeats: int):
    """(the median loop's and whole walk's real-time factors, the last walk) over ``repeats`` walks after a warm-up
    walk (which compiles, or loads the cache, and synthesises the law or loads it); the whole walk's time is its
    wall_s (the walk's less the law's synthesis and the kernels' warm-up)."""
    biped, request = table1_biped(), seed_walk()
    walk(request, biped, step_kernel_factory())
    loops, walls, result = [], [], None
    for _ in range(repeats):
        result = walk(request, biped, step_kernel_factory())
        loops.append(result["simulated_s"] / result["loop_s"])
        walls.append(result["simulated_s"] / result["wall_s"])  # the walk's, less compiling and synthesis
    return statistics.median(loops), statistics.median(walls), result


def main(repeats: int = 5) -> None:
    from cogait.devices.exoskeleton.walk_kernel import walk_step

    compiled_loop, compiled_walk, ours = _timed(lambda: walk_step, repeats)
    mujoco_loop, mujoco_walk, theirs = _timed(MujocoStep, repeats)
    a, b = ours["steps"][0].record, theirs["steps"][0].record
    rows = min(len(a), len(b))
    gap = float(np.abs(a[:rows, _R.q0:_R.q0 + 7] - b[:rows, _R.q0:_R.q0 + 7]).max())
    print(f"exoskeleton walk (6 steps, seed's patient and disturbance, H-infinity, adaptation), {repeats} repeats:")
    print(f"  dynamics and control: compiled {compiled_loop:7.1f}x real time, MuJoCo from Python {mujoco_loop:6.1f}x: "
          f"ratio {compiled_loop / mujoco_loop:5.1f}  (goal >= {GOAL_LOOP_X:.0f}x: "
          f"{'met' if compiled_loop >= GOAL_LOOP_X else 'missed'})")
    print(f"  whole walk:           compiled {compiled_walk:7.1f}x real time, MuJoCo from Python {mujoco_walk:6.1f}x: "
          f"ratio {compiled_walk / mujoco_walk:5.1f}  (goal >= {GOAL_WALK_X:.0f}x: "
          f"{'met' if compiled_walk >= GOAL_WALK_X else 'missed'})")
    print(f"  first step's joint angles, compiled against MuJoCo: largest difference {gap:.2e} rad")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
