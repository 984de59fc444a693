"""The Skywalker's load loop (cogait.devices.skywalker.controller): the observer that reads the leg's push on the
treadmill from the cam's encoder and torque, and the force loop closed through it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cogait.devices.skywalker.cam import drop
from cogait.devices.skywalker.channels import CHANNELS, SWING
from cogait.devices.skywalker.config import SkywalkerConfig, pack
from cogait.devices.skywalker.simulate import simulate

R = CHANNELS.ix


@pytest.fixture(scope="module")
def gait():
    return simulate(SkywalkerConfig(strides=3))


def _stance_after_first(run) -> np.ndarray:
    rows = run.rows
    return (rows[:, R.phase] != SWING) & (rows[:, R.time] > run.stride_starts[1])


def test_the_observer_reads_the_plants_contact_force(gait):
    """Where the cam's flank has a lever, the observer's load (from the encoder's rate and the torque given, by the
    treadmill's equation of motion) equals the plant's heel and toe normal forces (Hunt-Crossley) averaged over the
    period it read: within 2 N in half the stance periods and 20 N in 95 % of them, of loads that peak near 2 kN at
    the heel strikes."""
    rows = gait.rows
    true = rows[:, R.heel_normal] + rows[:, R.toe_normal]
    prof = pack(gait.config).profile
    lever = np.array([abs(drop(theta, prof)[1]) > 1e-3 for theta in rows[:, R.cam]])
    k = np.arange(2, len(rows))
    read = _stance_after_first(gait)[k] & lever[k - 1]
    # the load seen in period k is the mean over period k - 1, which the rows bracket by their ends
    error = np.abs(rows[k, R.load_seen] - 0.5 * (true[k - 1] + true[k - 2]))[read]
    assert read.sum() > 1000 and true.max() > 1000.0
    assert np.median(error) < 2.0 and np.percentile(error, 95) < 20.0, (np.median(error), np.percentile(error, 95))


def test_the_force_loop_keeps_the_foot_on_the_treadmill_under_the_laws_force(gait):
    """With the load loop (the default) the heel or the toe is on the treadmill in over 90 % of the stance periods
    and the contact force is within 20 N of the one the law asks (its preload where it asks less) in half of them;
    with the loop off (force_gain 0, the 40 kg treadmill carried by the law's force alone) the foot is off the
    surface in over a third of the stance: each heel strike and toe landing throws it."""
    def on_and_off(run):
        rows = run.rows
        true = rows[:, R.heel_normal] + rows[:, R.toe_normal]
        stance = _stance_after_first(run)
        asked = np.maximum(rows[:, R.force_z], run.config.preload_n)
        return (true[stance] > 0.0).mean(), np.median(np.abs(true - asked)[stance])

    share, gap = on_and_off(gait)
    assert share > 0.9 and gap < 20.0, (share, gap)
    share_off, _ = on_and_off(simulate(dataclasses.replace(gait.config, force_gain=0.0)))
    assert share_off < 2.0 / 3.0, share_off
