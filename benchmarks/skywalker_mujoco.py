"""The Skywalker's closed loop with MuJoCo as the plant under cogait's controller, stepped from Python (the
Lokomat's benchmark pattern, :mod:`mujoco_baseline`), and ``make bench``'s Skywalker lines.

:class:`MujocoSkywalker` runs the same trial as :func:`cogait.devices.skywalker.simulate.simulate` the way a Python
user of MuJoCo would: a Python loop over 1 ms periods that calls cogait's own sensor step
(:func:`cogait.devices.skywalker.composition.sense`) and controller
(:func:`cogait.devices.skywalker.controller.control`) on the same arrays as the compiled
:func:`~cogait.devices.skywalker.composition.run_stride`, then takes the plant's substeps (0.25 ms). In each substep
MuJoCo gives the heel's and the toe's positions and velocities (its own kinematics: sites on link 2 and frame
sensors), cogait's contact law (:func:`cogait.models.belt_contact.contact_force`) and cam
(:func:`cogait.devices.skywalker.cam.drop`) give the forces, MuJoCo turns them into joint torques (``mj_applyFT``,
J^T F at the point) and, with the knee's stop and the disturbance, integrates the leg (its Euler: semi-implicit, as
the plant's). The treadmill on its cam and the belt have no rigid-body counterpart in MuJoCo (a body whose height is
f(theta) of another coordinate), so their two states are integrated here with the plant's formulas
(:func:`cogait.devices.skywalker.plant.substep`). MuJoCo's own contacts are off.

Not reproduced: the event log (the plant's contact events refine times only; they change no state) and the stride's
end at a heel strike: the loop runs a given number of periods.

Run as a script it prints, on this machine: the compiled loop's and the MuJoCo loop's real-time factors (median of
repeats, after a warm-up call) and their ratio, with the goal (>= 5,000x real time for cogait's), and the heel paths'
largest difference over the first stance (goal <= 1 mm).
"""

from __future__ import annotations

import math
import statistics
import time

import mujoco
import numpy as np

from cogait.devices.skywalker.cam import drop
from cogait.devices.skywalker.channels import CHANNELS, CONTROLLER_STATE, PLANT, PLANT_STATE, SENSORS
from cogait.devices.skywalker.composition import EVENTS, STRIDE_MIN_S, disturbance, run_stride, sense
from cogait.devices.skywalker.config import Packed, SkywalkerConfig, pack
from cogait.devices.skywalker.controller import control
from cogait.devices.skywalker.simulate import STRIDE_LIMIT_S, initial_state, simulate, tracking_state
from cogait.models.belt_contact import contact_force
from cogait.models.link_point import POINT
from cogait.models.offset_link import OFFSET_LEG

_S = PLANT_STATE.ix
_Q = PLANT.ix
_R = CHANNELS.ix
_X = CONTROLLER_STATE.ix
_L = OFFSET_LEG.ix
_P = POINT.ix

#: the goals of issue 19: the compiled loop's speed, and the heel paths' agreement
GOAL_X_REAL_TIME = 5000.0
GOAL_HEEL_M = 1e-3
#: the comparison's length: the first stance (0.8 s), which the default gait does walk
STANCE_PERIODS = 800


def leg_mjcf(packed: Packed, timestep_s: float, integrator: str = "Euler") -> str:
    """The leg of ``packed`` hanging from a fixed hip at the origin: the thigh, then link 2 (shank plus foot, the
    combined body of :mod:`cogait.models.offset_link`) with the heel and the toe as sites, and frame sensors for the
    sites' world positions and velocities. Hip axis -y (+q1 swings the thigh forward), knee axis +y (+q2 turns the
    shank back), so MuJoCo's qpos is cogait's (q1, q2); in the links' frames x is forward and -z down the link."""
    p, link2 = packed.leg, packed.model.link2
    m1, l1, r1, i1 = (float(p[i]) for i in (_L.thigh_mass, _L.thigh_length, _L.thigh_com, _L.thigh_inertia))
    m2, i2 = float(link2.mass_kg), float(link2.inertia_com_kgm2)
    sites = "".join(f'\n        <site name="{name}" pos="{float(pt[_P.forward])!r} 0 {-float(pt[_P.along])!r}"/>'
                    for name, pt in (("heel", packed.heel), ("toe", packed.toe)))
    g = float(p[_L.gravity])
    return f"""<mujoco model="skywalker_leg">
  <option gravity="0 0 {-g!r}" timestep="{timestep_s!r}" integrator="{integrator}">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
    <body name="thigh">
      <joint name="hip" type="hinge" axis="0 -1 0"/>
      <inertial pos="0 0 {-r1!r}" mass="{m1!r}" diaginertia="{i1!r} {i1!r} {i1!r}"/>
      <body name="link2" pos="0 0 {-l1!r}">
        <joint name="knee" type="hinge" axis="0 1 0"/>
        <inertial pos="{float(link2.com_forward_m)!r} 0 {-float(link2.com_along_m)!r}" mass="{m2!r}"
                  diaginertia="{i2!r} {i2!r} {i2!r}"/>{sites}
      </body>
    </body>
  </worldbody>
  <sensor>
    <framepos objtype="site" objname="heel"/>
    <framelinvel objtype="site" objname="heel"/>
    <framepos objtype="site" objname="toe"/>
    <framelinvel objtype="site" objname="toe"/>
  </sensor>
</mujoco>"""


class MujocoSkywalker:
    """One trial of ``config`` from its first heel strike (simulate's initial state) with MuJoCo as the plant;
    ``substeps`` (default: the config's) MuJoCo steps per control period, with ``integrator`` (MJCF's name; Euler
    is the plant's scheme, a finer step or RK4 shows how far the plant's step is from converged)."""

    def __init__(self, config: SkywalkerConfig, substeps: int | None = None, integrator: str = "Euler"):
        self.config = config
        self.packed = packed = pack(config)
        self.substeps = int(packed.plant[_Q.substeps]) if substeps is None else substeps
        self.h = config.period_s / self.substeps
        self.model = mujoco.MjModel.from_xml_string(leg_mjcf(packed, self.h, integrator))
        self.data = mujoco.MjData(self.model)
        self.state, self.cs = initial_state(config, packed)
        self.data.qpos[:] = self.state[[_S.hip, _S.knee]]
        self.data.qvel[:] = self.state[[_S.hip_rate, _S.knee_rate]]
        self.link2 = self.model.body("link2").id
        self.heel_site, self.toe_site = self.model.site("heel").id, self.model.site("toe").id
        inclination = float(packed.plant[_Q.inclination])
        self._turn = math.cos(inclination), math.sin(inclination)
        self.t = 0.0
        # mj_step2 integrates by Euler only; RK4 (a convergence check) takes a whole mj_step after mj_forward, the
        # substep's forces held over its four stages
        self._split = integrator == "Euler"

    def _contact(self, theta, theta_rate, belt_speed, out):
        """The heel's and the toe's contact at MuJoCo's current kinematics (after mj_step1 or mj_forward): writes
        the world-frame forces to ``out`` (heel fx, fz, toe fx, fz) and returns (heel N, heel F_t, toe N, toe F_t,
        f', f'', surface z) as plant.forces and plant.substep compute them."""
        plant, contact = self.packed.plant, self.packed.contact
        f, f1, f2 = drop(theta, self.packed.profile)
        surface_z = plant[_Q.top_z] - f
        surface_vz = -f1 * theta_rate
        hx, _, hz, hvx, _, hvz, tx, _, tz, tvx, _, tvz = self.data.sensordata
        hn, ht = contact_force(surface_z - hz, surface_vz - hvz, -belt_speed - hvx, contact)
        tn, tt = contact_force(surface_z - tz, surface_vz - tvz, -belt_speed - tvx, contact)
        # the contact's forces in the treadmill's frame turned into the world's (eq. 7)
        c, s = self._turn
        out[0], out[1], out[2], out[3] = c * ht - s * hn, s * ht + c * hn, c * tt - s * tn, s * tt + c * tn
        return hn, ht, tn, tt, f1, f2, surface_z

    def run(self, periods: int, noise: np.ndarray | None = None, pulses: np.ndarray | None = None) -> np.ndarray:
        """``periods`` control periods from the trial's start (or where the last call stopped): the rows of
        :data:`CHANNELS` (time, joints, heel, toe, surface, cam, belt, contact forces, commands, phase,
        disturbance; the rest zero), row k at the end of period k as run_stride's. ``noise`` (periods, 4): the
        marker's per period; ``pulses``: the disturbance's (rows: start [s], end [s], hip, knee)."""
        p, model, data = self.packed, self.model, self.data
        plant, cp = p.plant, p.controller
        leg, heel, toe, prof = p.leg, p.heel, p.toe, p.profile
        noise = np.zeros((periods, 4)) if noise is None else noise
        pulses = np.zeros((0, 4)) if pulses is None else pulses
        dt, h, n = self.config.period_s, self.h, self.substeps
        m, g = plant[_Q.treadmill_mass], plant[_Q.gravity]
        inertia, damping = plant[_Q.cam_inertia], plant[_Q.cam_damping]
        stop_k, stop_c = plant[_Q.knee_stop_stiffness], plant[_Q.knee_stop_damping]
        lag = h / (plant[_Q.belt_time_constant] + h)
        state, cs = self.state, self.cs
        sensors = np.zeros(SENSORS.size)
        rows = CHANNELS.zeros(periods)
        world = np.zeros(4)
        heel_force, toe_force, zero3 = np.zeros(3), np.zeros(3), np.zeros(3)
        qfrc = np.zeros(model.nv)
        # views into MuJoCo's data, valid for the data's life
        heel_at, toe_at = data.site_xpos[self.heel_site], data.site_xpos[self.toe_site]
        qpos, qvel, applied = data.qpos, data.qvel, data.qfrc_applied
        link2 = self.link2
        step1 = mujoco.mj_step1 if self._split else mujoco.mj_forward
        step2 = mujoco.mj_step2 if self._split else mujoco.mj_step
        apply = mujoco.mj_applyFT
        theta, theta_rate = state[_S.cam], state[_S.cam_rate]
        belt_x, belt_v = state[_S.belt_position], state[_S.belt_speed]
        t0 = self.t
        torque = state[_S.cam_torque]  # what the cam's drive gave last (the trial's start: holding the treadmill)
        belt = asked_torque = asked_belt = hip_d = knee_d = 0.0

        def record(row, t, contact):
            hn, ht, tn, tt, _, _, surface_z = contact
            row[_R.time] = t
            row[_R.hip], row[_R.knee], row[_R.hip_rate], row[_R.knee_rate] = qpos[0], qpos[1], qvel[0], qvel[1]
            row[_R.heel_x], row[_R.heel_z], row[_R.toe_x], row[_R.toe_z] = heel_at[0], heel_at[2], toe_at[0], toe_at[2]
            row[_R.surface_z], row[_R.cam], row[_R.cam_rate], row[_R.belt_speed] = surface_z, theta, theta_rate, belt_v
            row[_R.heel_normal], row[_R.heel_tangential], row[_R.toe_normal], row[_R.toe_tangential] = hn, ht, tn, tt
            row[_R.cam_torque], row[_R.belt_command] = torque, belt
            row[_R.cam_torque_asked], row[_R.belt_command_asked] = asked_torque, asked_belt
            row[_R.phase] = cs[_X.phase]
            row[_R.hip_disturbance], row[_R.knee_disturbance] = hip_d, knee_d

        for k in range(periods):
            t = t0 + k * dt
            for j in range(n):
                step1(model, data)
                contact = self._contact(theta, theta_rate, belt_v, world)
                hn, _, tn, _, f1, f2, _ = contact
                if j == 0:
                    if k > 0:  # the state reached at the end of period k - 1
                        record(rows[k - 1], t, contact)
                    # the period's command from what the device measures, as run_stride's
                    state[_S.hip], state[_S.knee], state[_S.hip_rate], state[_S.knee_rate] = qpos[0], qpos[1], \
                        qvel[0], qvel[1]
                    state[_S.cam], state[_S.cam_rate], state[_S.belt_position], state[_S.belt_speed] = \
                        theta, theta_rate, belt_x, belt_v
                    state[_S.cam_torque] = torque
                    sense(state, heel, noise[k], sensors)
                    torque, belt, asked_torque, asked_belt = control(t, sensors, cs, cp, leg, heel, toe, prof)[:4]
                    hip_d, knee_d = disturbance(t, pulses)
                # J^T F of each point's force, by MuJoCo's Jacobian at the point, then the knee's extension stop
                # and the disturbance, all as generalised forces held over the substep
                qfrc[:] = 0.0
                heel_force[0], heel_force[2], toe_force[0], toe_force[2] = world
                apply(model, data, heel_force, zero3, heel_at, link2, qfrc)
                apply(model, data, toe_force, zero3, toe_at, link2, qfrc)
                q2, qd2 = qpos[1], qvel[1]
                stop = -stop_k * q2 - stop_c * min(qd2, 0.0) if q2 < 0.0 else 0.0
                applied[0] = qfrc[0] + hip_d
                applied[1] = qfrc[1] + stop + knee_d
                step2(model, data)
                # the treadmill on its cam and the belt, by plant.substep's semi-implicit Euler
                load = (m * g + hn + tn) * f1
                theta_acc = ((torque + load - m * f1 * f2 * theta_rate * theta_rate - damping * theta_rate)
                             / (inertia + m * f1 * f1))
                theta_rate += h * theta_acc
                theta += h * theta_rate
                belt_v += lag * (belt - belt_v)
                belt_x += h * belt_v
        mujoco.mj_forward(model, data)  # the kinematics of the state reached, for the last row
        self.t = t0 + periods * dt
        record(rows[periods - 1], self.t, self._contact(theta, theta_rate, belt_v, world))
        state[_S.hip], state[_S.knee], state[_S.hip_rate], state[_S.knee_rate] = qpos[0], qpos[1], qvel[0], qvel[1]
        state[_S.cam], state[_S.cam_rate], state[_S.belt_position], state[_S.belt_speed] = \
            theta, theta_rate, belt_x, belt_v
        state[_S.cam_torque] = torque
        return rows


def compiled_stride(config: SkywalkerConfig, periods: int, packed: Packed | None = None) -> tuple[np.ndarray, float]:
    """cogait's compiled loop (run_stride) for up to ``periods`` periods from the trial's start, no marker noise and
    no disturbance: (its rows, the call's wall time [s])."""
    packed = pack(config) if packed is None else packed
    state, cs = initial_state(config, packed)
    rows = CHANNELS.zeros(periods)
    log = EVENTS.log(256)
    noise = np.zeros((periods, 6))
    cam, est, ring = tracking_state(config, state)
    p = packed
    start = time.perf_counter()
    n, _, _, _ = run_stride(state, cs, 0, config.period_s, periods, noise, np.zeros((0, 4)), p.leg, p.heel, p.toe,
                            p.contact, p.profile, p.plant, p.controller, p.leg, p.heel, p.toe, p.profile, cam,
                            p.camera, est, ring, p.estimator, rows, log, 0, STRIDE_MIN_S)
    return rows[:n], time.perf_counter() - start


def heel_difference(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance between two runs' heels at the same periods [m]."""
    n = min(len(a), len(b))
    return float(np.max(np.hypot(a[:n, _R.heel_x] - b[:n, _R.heel_x], a[:n, _R.heel_z] - b[:n, _R.heel_z])))


def default_config() -> SkywalkerConfig:
    """The default trial, one stride, without marker noise (the comparison's)."""
    return SkywalkerConfig(strides=1, marker_noise_m=0.0, marker_rate_noise_m_s=0.0)


def bare_stepping_s(config: SkywalkerConfig, periods: int) -> float:
    """Seconds for a Python loop that only hands MuJoCo the leg's generalised forces and steps it, ``periods``
    periods of the config's substeps: what any MuJoCo Python loop of this leg pays before its contact and controller
    (a floor, not the baseline)."""
    backend = MujocoSkywalker(config)
    model, data = backend.model, backend.data
    tau = np.zeros(model.nv)
    start = time.perf_counter()
    for _ in range(periods * backend.substeps):
        data.qfrc_applied[:] = tau
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def main(repeats: int = 7) -> int:
    config = default_config()
    periods = int(round(STRIDE_LIMIT_S / config.period_s))  # one stride's limit: the default gait runs all of it
    packed = pack(config)
    simulate(config)  # compiled (or loaded from numba's cache) outside the timing
    walls, trial_walls, reference = [], [], None
    for _ in range(repeats):  # interleaved, so that a busy spell of the machine falls on both
        reference, wall = compiled_stride(config, periods, packed)
        walls.append(wall)
        trial_walls.append(simulate(config).wall_s)
    simulated = len(reference) * config.period_s
    MujocoSkywalker(config).run(10)  # the controller's and the contact's kernels loaded outside the timing
    base_walls, mj = [], None
    for _ in range(max(3, repeats // 2)):
        backend = MujocoSkywalker(config)
        start = time.perf_counter()
        mj = backend.run(len(reference))
        base_walls.append(time.perf_counter() - start)
    floor_s = bare_stepping_s(config, len(reference))
    base_rtf = simulated / statistics.median(base_walls)
    print(f"Skywalker closed loop, default config: {simulated:.1f} s simulated ({len(reference)} periods x "
          f"{int(packed.plant[_Q.substeps])} substeps of {1e3 * config.period_s / packed.plant[_Q.substeps]:.2f} ms), "
          "median of repeats, one process")
    print(f"{'loop':32s} {'wall ms':>9s} {'best ms':>9s} {'x real time':>12s} {'x MuJoCo loop':>14s}")
    rtf = None
    for name, ws in (("cogait run_stride (compiled)", walls), ("cogait simulate (whole trial)", trial_walls),
                     ("MuJoCo Python loop", base_walls)):
        x = simulated / statistics.median(ws)
        rtf = x if rtf is None else rtf
        print(f"{name:32s} {1e3 * statistics.median(ws):9.2f} {1e3 * min(ws):9.2f} {x:12.0f} {x / base_rtf:14.1f}")
    floor_rtf = simulated / floor_s
    print(f"{'MuJoCo mj_step alone':32s} {1e3 * floor_s:9.2f} {'':>9s} {floor_rtf:12.0f} {floor_rtf / base_rtf:14.1f}")
    verdict = "met" if rtf >= GOAL_X_REAL_TIME else "NOT met"
    print(f"goal: cogait's compiled loop >= {GOAL_X_REAL_TIME:.0f}x real time: {verdict} ({rtf:.0f}x; "
          f"{rtf / base_rtf:.0f}x the MuJoCo loop)")
    stance = heel_difference(reference[:STANCE_PERIODS], mj[:STANCE_PERIODS])
    whole = heel_difference(reference, mj)
    verdict = "met" if stance <= GOAL_HEEL_M else "NOT met"
    print(f"heel path, cogait vs MuJoCo: max |diff| {1e3 * stance:.1e} mm over the first stance "
          f"({STANCE_PERIODS * config.period_s:.1f} s; goal <= {1e3 * GOAL_HEEL_M:.0f} mm: {verdict}), "
          f"{1e3 * whole:.1e} mm over all {simulated:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
