"""Named layouts of packed arrays (cogait.layout) and the Lokomat's declarations (cogait.devices.lokomat.channels)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from cogait.devices.lokomat import channels as ch
from cogait.layout import Layout

DRIVE_LIKE = Layout("example", [("lead", "m"), ("mass", "kg"), ("gain", "")])
_IX = DRIVE_LIKE.ix


def test_pack_unpack_round_trip_by_name():
    """pack puts each named value at its field's place; unpack reads them back; column looks one up."""
    p = DRIVE_LIKE.pack(mass=2.0, gain=3.0, lead=1.0)
    np.testing.assert_array_equal(p, [1.0, 2.0, 3.0])
    assert DRIVE_LIKE.unpack(p) == {"lead": 1.0, "mass": 2.0, "gain": 3.0}
    rows = np.stack([p, 2 * p])
    np.testing.assert_array_equal(DRIVE_LIKE.column(rows, "mass"), [2.0, 4.0])
    assert DRIVE_LIKE.unit("mass") == "kg"


def test_missing_unknown_and_misshapen_are_errors():
    """A missing or unknown field, or an array of the wrong length, is refused with the layout's name."""
    with pytest.raises(KeyError, match="missing"):
        DRIVE_LIKE.pack(lead=1.0, mass=2.0)
    with pytest.raises(KeyError, match="unknown"):
        DRIVE_LIKE.pack(lead=1.0, mass=2.0, gain=3.0, extra=4.0)
    with pytest.raises(ValueError, match="example"):
        DRIVE_LIKE.unpack(np.zeros(4))
    with pytest.raises(ValueError):
        Layout("bad", [("a", ""), ("a", "")])


@numba.njit
def _read(p):
    return p[_IX.mass] * p[_IX.gain]


def test_kernels_index_by_name():
    """A kernel reads fields through the layout's index tuple (a compile-time constant)."""
    assert _read(DRIVE_LIKE.pack(lead=1.0, mass=2.0, gain=3.0)) == 6.0


def test_lokomat_channels_have_every_joint_and_quantity():
    """The samples hold four quantities for four joints (16 channels), the record the time first; every joint's
    column of each quantity is distinct; the result's joint order covers the same joints."""
    assert ch.SAMPLES.size == 16
    assert ch.RECORD.size == 17 and ch.RECORD.names[0] == "time"
    assert ch.RECORD.names[1:] == ch.SAMPLES.names
    columns = {c for quantity in (ch.ANGLE, ch.REFERENCE, ch.ACTIVE_TORQUE, ch.MEASURED_TORQUE)
               for leg in quantity for c in leg}
    assert columns == set(range(16))
    assert sorted(ch.RESULT_JOINTS) == sorted(ch.JOINTS)


def test_the_fused_kernels_lanes_are_the_channels_joint_order():
    """The fused kernel's lane of (leg, joint) is that joint's place in the channels' order, so its quad stores land
    in the named columns."""
    from cogait.devices.lokomat._fast.profile import joint_lane

    for leg in range(2):
        for joint in range(2):
            assert ch.JOINTS[joint_lane(leg, joint)] == ch.joint_name(leg, joint)
            # the kernel stores quantity q's quad at columns len(JOINTS) q .. len(JOINTS) q + 3
            q = [name for name, _ in ch.QUANTITIES].index("measured_torque")
            column = len(ch.JOINTS) * q + joint_lane(leg, joint)
            assert ch.SAMPLES.names[column] == f"{ch.joint_name(leg, joint)}_measured_torque"
