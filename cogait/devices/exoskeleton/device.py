"""The simulated exoskeleton as a :class:`cogait.devices.base.Device`: what a runtime drives, one control period at a
time, without knowing that it is simulated.

The orthosis is read and commanded by leg (:data:`~cogait.devices.exoskeleton.channels.SENSORS`,
:data:`~cogait.devices.exoskeleton.channels.COMMAND`: left, right), as its encoders, cuffs and drives are; the
device maps legs to the chain's roles (stance, swing), which swap at every heel strike. The world inside is the
offline walk's (plant.period: the contacts, the stance foot's roll, eq. (22)'s patient walking its own gait from
each heel strike), so that a runtime and ``cogait exoskeleton simulate`` step the same physics. A heel strike within
a period re-roots the chain (heel_strike.land) and the rest of the period runs in the new one under the same
command. Disabled, the drives hold no torque; braked, every joint is held where it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogait.devices.base import DriveSwitch
from cogait.devices.events import EventLog
from cogait.devices.exoskeleton.body import Biped, biped_chain, table1_biped
from cogait.devices.exoskeleton.channels import COMMAND, CONTACT, SENSORS
from cogait.devices.exoskeleton.heel_strike import land
from cogait.devices.exoskeleton.joints import PHYSICAL_FROM_DRIVEN, gait_joints
from cogait.devices.exoskeleton.pattern import PatternShape, plan_step
from cogait.devices.exoskeleton.plant import (
    PLANT_EVENTS,
    patient_torque,
    period,
    physical_angles,
    stance_roll,
)
from cogait.devices.exoskeleton.step_adaptation import VirtualPatient, optimal_gait, patient_gait, patient_stiffness
from cogait.devices.exoskeleton.walk import STANCE_FIRST, STRIKE_TOLERANCE_M, plant_parameters, roll_duration
from cogait.devices.exoskeleton.walk_kernel import initial_contact
from cogait.errors import ConfigError, check_range
from cogait.units import GRAVITY_M_S2

_S = SENSORS.ix
_C = CONTACT.ix
#: a leg's three joints among the orthosis's by role: the stance leg's, the swing leg's
STANCE_JOINTS, SWING_JOINTS = slice(0, 3), slice(3, 6)


@dataclass(frozen=True)
class ExoskeletonWorld:
    """The simulated world: the gait the walk stands in at the start (D_s [m], T_c [s]; its pattern's first pose,
    the right leg standing), the patient's own gait (None: a passive patient), the control rate [Hz], and how near
    the ground the swing heel strikes [m] (the offline walk's: 1 mm into it; a runtime without the pattern's clock
    may want 0)."""

    start: tuple[float, float] = (0.5, 0.9)
    patient: tuple[float, float] | None = None
    rate_hz: float = 1000.0
    strike_tolerance_m: float = STRIKE_TOLERANCE_M

    def __post_init__(self):
        check_range("rate_hz", self.rate_hz, 200.0, 10000.0, "Hz")
        check_range("strike_tolerance_m", self.strike_tolerance_m, -0.01, 0.01, "m")


class SimulatedExoskeleton(DriveSwitch):
    """The exoskeleton of ``world`` on ``biped`` (Table I's by default); the drives start disabled."""

    def __init__(self, world: ExoskeletonWorld = ExoskeletonWorld(), biped: Biped | None = None,
                 shape: PatternShape | None = None):
        self.biped = table1_biped() if biped is None else biped
        self.shape = PatternShape() if shape is None else shape
        self.world = world
        self.control_period_s = 1.0 / world.rate_hz
        self.links = biped_chain(self.biped, "heel")
        gait, _ = optimal_gait(*world.start, self.biped, self.shape)
        step = plan_step(gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, self.biped, self.shape)
        self._roll_s = roll_duration(step)
        # sampled as the walk samples its reference, whose first rates the walk starts from
        ref = gait_joints(step, self.biped, 2.0 * world.rate_hz, self.shape.trunk_rad,
                          samples=2 * int(round(gait.Tc * world.rate_hz)) + 1)
        self.q, self.qd = ref.q[0].copy(), ref.qd[0].copy()
        self.root = ref.root.copy()
        self._near = ref.q[0].copy()  # the branch of the joint angles every step re-roots to
        self._patient = None
        if world.patient is not None:
            wants = patient_gait(gait, *world.patient, self.biped, self.shape)
            self._patient = VirtualPatient(wants, patient_stiffness(gait, wants, self.biped, self.shape))
        self.stance_leg = STANCE_FIRST  # the right leg stands first
        self._new_step()
        self._command = np.zeros(6)  # by leg (COMMAND), at the orthosis's joints
        self._log = PLANT_EVENTS.log(4096)
        self._count = 0
        self._sample = 0

    def _new_step(self) -> None:
        self._plant = plant_parameters(self.biped, self.root, self._roll_s, self.world.strike_tolerance_m)
        self._contact = initial_contact(self.q, self.links, self.root, self._plant)
        self._step_q0, self._step_qd0 = self.q[0], self.qd[0]
        self._step_t = 0.0

    def _roles(self) -> np.ndarray:
        """The orthosis's joints by role (stance, swing) in LEGS order: [stance leg's index, swing leg's]."""
        return np.array([self.stance_leg, 1 - self.stance_leg])

    def _by_leg(self, by_role: np.ndarray) -> np.ndarray:
        """(left hip, knee, ankle, right hip, knee, ankle) of values by role (stance hip..., swing hip...)."""
        out = np.empty(6)
        stance, swing = self._roles()
        out[3 * stance:3 * stance + 3] = by_role[STANCE_JOINTS]
        out[3 * swing:3 * swing + 3] = by_role[SWING_JOINTS]
        return out

    def _by_role(self, by_leg: np.ndarray) -> np.ndarray:
        stance, swing = self._roles()
        return np.concatenate([by_leg[3 * stance:3 * stance + 3], by_leg[3 * swing:3 * swing + 3]])

    def _target(self, t: float) -> np.ndarray:
        """The patient's own angles (6,) by role, t s after this step's heel strike."""
        if self._patient is None:
            return physical_angles(self.q)
        return self._patient.angles(np.array([t]), self.biped, self.shape)[0]

    def read_sensors(self) -> dict[str, np.ndarray | int]:
        """Every SENSORS field, and the reading's ``sequence`` number."""
        angles = physical_angles(self.q)
        rates = PHYSICAL_FROM_DRIVEN @ self.qd[1:]
        stiffness = self._stiffness()
        interaction = patient_torque(self.q, self._target(self._step_t), stiffness)
        readings = SENSORS.zeros(1)[0]
        for offset, values in ((_S.left_hip, angles), (_S.left_hip_rate, rates),
                               (_S.left_hip_interaction, interaction)):
            readings[offset:offset + 6] = self._by_leg(values)
        stance, swing = self._roles()
        readings[_S.left_contact + stance] = 1.0
        readings[_S.left_contact + swing] = float(self._contact[_C.pinned] > 0.0)
        readings[_S.stance_leg] = float(self.stance_leg)
        return {**{name: float(readings[k]) for k, name in enumerate(SENSORS.names)}, "sequence": self._sample}

    def _stiffness(self) -> np.ndarray:
        return self._patient.stiffness_nm_per_rad if self._patient is not None else np.zeros(6)

    def write_command(self, command: np.ndarray) -> None:
        """Hold ``command`` (COMMAND: each leg's hip, knee and ankle torque [N m]) over the next period; nothing
        while disabled."""
        command = np.asarray(command, dtype=np.float64).reshape(COMMAND.size)
        if not np.all(np.isfinite(command)):
            raise ConfigError("command", command.tolist(), "finite torques", "N m")
        self._command = command.copy() if self._enabled else np.zeros(6)  # by leg: the roles swap at a strike

    def step(self) -> None:
        """One control period of the world (module docstring)."""
        if self._braked:
            self.qd[:] = 0.0
            self._sample += 1
            return
        remaining = 1.0
        while remaining > 1e-12:
            dt = remaining * self.control_period_s
            self.q[0], self.qd[0], self._contact[_C.root_acc] = stance_roll(self._step_t, self._step_q0,
                                                                             self._step_qd0, self._roll_s)
            tau = np.zeros(7)
            tau[1:] = PHYSICAL_FROM_DRIVEN.T @ self._by_role(self._command)
            t_now = self._sample * self.control_period_s + (1.0 - remaining) * self.control_period_s
            q, qd, _, _, self._count, struck = period(
                self.q, self.qd, dt, tau, self._target(self._step_t), self._target(self._step_t + dt),
                self._stiffness(), self.links, GRAVITY_M_S2, self.root, self._plant, self._contact, self._log,
                self._count, t_now, self._sample, np.empty_like(self._contact))
            if struck < 0.0:
                self.q, self.qd = q, qd
                self._step_t += dt
                # the roll is the world's: on its profile between periods too
                self.q[0], self.qd[0], self._contact[_C.root_acc] = stance_roll(
                    self._step_t, self._step_q0, self._step_qd0, self._roll_s)
                break
            self._strike(q, qd)
            remaining *= 1.0 - struck
        self._sample += 1

    def _strike(self, q: np.ndarray, qd: np.ndarray) -> None:
        """The heel strike's reset: the impact, the chain re-rooted at the landed heel, the legs' roles swapped."""
        landing = land(q, qd, self.links, self.root, self.biped, self._near)
        self.q, self.qd, self.root = landing.q, landing.qd, landing.root
        self.stance_leg = 1 - self.stance_leg
        self._new_step()

    def events(self) -> EventLog:
        """The world's events so far."""
        return EventLog.of(PLANT_EVENTS, self._log, self._count)

    def _hold_nothing(self) -> None:
        """No torque (braked, every joint also held where it is)."""
        self._command[:] = 0.0

