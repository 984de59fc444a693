"""The simulated exoskeleton as a Device: its layouts, the same physics as the offline walk, the legs' roles
swapped at a heel strike, and its drives off and braked."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.devices.base import Device
from cogait.devices.exoskeleton.body import table1_biped
from cogait.devices.exoskeleton.channels import COMMAND, SENSORS, STEP_RECORD
from cogait.devices.exoskeleton.device import ExoskeletonWorld, SimulatedExoskeleton
from cogait.devices.exoskeleton.feedback_law import computed_torque
from cogait.devices.exoskeleton.joints import gait_joints
from cogait.devices.exoskeleton.pattern import plan_step
from cogait.devices.exoskeleton.plant import PHYSICAL_FROM_GENERALISED
from cogait.devices.exoskeleton.step_adaptation import optimal_gait
from cogait.devices.exoskeleton.tracking_lpv import TrackingDesign
from cogait.devices.exoskeleton.walk import WalkRequest, walk
from cogait.devices.exoskeleton.walk_kernel import law_torque
from cogait.errors import ConfigError
from cogait.units import GRAVITY_M_S2

BIPED = table1_biped()
LAW = computed_torque(TrackingDesign())


def _reference(rate_hz=1000.0, extra=0):
    gait, _ = optimal_gait(0.5, 0.9, BIPED, WalkRequest().shape)
    step = plan_step(gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, BIPED)
    periods = int(round(gait.Tc * rate_hz)) + extra
    return gait_joints(step, BIPED, 2.0 * rate_hz, samples=2 * periods + 1), periods


def _drive_one(device, ref, k):
    """Period ``k`` of the walk's computed-torque law, run from outside through write/step (it reads the chain's
    state: a privileged controller, to compare the physics)."""
    device.enable()
    tau = law_torque(device.q, device.qd, ref.q[2 * k], ref.qd[2 * k], ref.qdd[2 * k], device.links, GRAVITY_M_S2,
                     device.root, device._plant, device._contact, *LAW.arrays())
    device.write_command(device._by_leg(PHYSICAL_FROM_GENERALISED @ tau[1:]))
    device.step()


def _drive(device, ref, periods):
    """``periods`` periods of :func:`_drive_one`; the chain's q at each period's start."""
    walked = []
    for k in range(periods):
        walked.append(device.q.copy())
        _drive_one(device, ref, k)
    return np.array(walked)


def test_the_simulated_exoskeleton_is_a_device_with_every_field_in_a_layout():
    """It implements Device; its reading has every SENSORS field (and a sequence), its command is COMMAND."""
    device = SimulatedExoskeleton()
    assert isinstance(device, Device)
    reading = device.read_sensors()
    assert set(reading) == set(SENSORS.names) | {"sequence"}
    assert reading["stance_leg"] == 1.0 and reading["right_contact"] == 1.0 and reading["left_contact"] == 1.0
    assert COMMAND.size == 6
    with pytest.raises(ConfigError):
        device.write_command(np.full(6, np.nan))


def test_the_device_steps_the_same_physics_as_the_offline_walk():
    """Driven period by period by the walk's own law, the device walks the offline walk's first step to 1e-9 rad."""
    ref, periods = _reference()
    offline = walk(WalkRequest(steps=1, controller="computed_torque", disturbance=None), BIPED)["steps"][0]
    walked = _drive(SimulatedExoskeleton(), ref, periods)
    ix = STEP_RECORD.ix
    np.testing.assert_allclose(walked[:len(offline.record)], offline.record[:, ix.q0:ix.q0 + 7], atol=1e-9)


def test_a_heel_strike_swaps_the_legs_roles_and_is_logged():
    """Walked past its heel strike (struck where it touches), the right leg swings and the left stands; the
    event is in the log and the left leg's angles carry on from the swing leg's."""
    ref, periods = _reference(extra=40)
    device = SimulatedExoskeleton(ExoskeletonWorld(strike_tolerance_m=0.0))
    before = None
    for k in range(periods):
        if device.stance_leg == 1:
            before = device.read_sensors()
        _drive_one(device, ref, k)
        if device.stance_leg == 0:
            break
    assert device.stance_leg == 0
    assert len(device.events().times("heel_strike")) == 1
    after = device.read_sensors()
    assert after["stance_leg"] == 0.0 and after["left_contact"] == 1.0
    assert after["left_knee"] == pytest.approx(before["left_knee"], abs=0.02)
    # a command by leg still reaches the same leg's drives once the roles have swapped
    command = np.arange(1.0, 7.0)
    device.write_command(command)
    np.testing.assert_array_equal(device._by_leg(device._by_role(device._command)), command)
    assert device._by_role(device._command)[:3].tolist() == [1.0, 2.0, 3.0]  # the left leg, now the stance leg


def test_disabled_the_drives_hold_nothing_and_braked_every_joint_holds():
    """A disabled device drops its command and its body sags under gravity; a braked one keeps its joints' angles
    over 100 periods."""
    device = SimulatedExoskeleton()
    device.write_command(np.full(6, 50.0))
    assert np.all(device._command == 0.0)
    start = device.q.copy()
    for _ in range(50):
        device.step()
    assert np.abs(device.q[1:] - start[1:]).max() > 0.01 and np.all(np.isfinite(device.q))
    device.brake()
    held = device.q.copy()
    for _ in range(100):
        device.step()
    np.testing.assert_array_equal(device.q, held)
    assert device.braked
    assert device.read_sensors()["sequence"] == 150
