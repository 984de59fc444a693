"""The virtual patient's active torque in the fused kernel's lanes, one compiled form per coupling.

The coupling is chosen by the *type* of what the kernel is given (:class:`JointSprings` or :class:`BraceSprings`),
so each coupling gets its own compiled kernel, built on first use: the joint springs' kernel keeps its per-sample
code free of the braces' (a branch between the two in one kernel cost the PD trial 30 % and the impedance trial
50 %, measured). :func:`patient_springs` builds the right one from the packed patient and legs.
"""

from __future__ import annotations

from collections import namedtuple

import numba
from numba.core import types
from numba.extending import overload

from cogait.devices.lokomat._fast.lanes import lane, quad, zip_joints
from cogait.models.two_link import L1, L2
from cogait.patient.brace_coupling import brace_torque
from cogait.patient.virtual_patient import BRACE_COUPLING, PATIENT

_PAT = PATIENT.ix

#: spring-dampers at the joints [N m/rad, N m s/rad]
JointSprings = namedtuple("JointSprings", ["hip_stiffness", "hip_damping", "knee_stiffness", "knee_damping"])
#: spring-dampers at the braces: per leg (right, left) the thigh's length and the cuffs' distances [m], the
#: springs [N/m] and dampers [N s/m]
BraceSprings = namedtuple("BraceSprings", ["thigh_right", "thigh_left", "thigh_cuff_right", "thigh_cuff_left",
                                           "shank_cuff_right", "shank_cuff_left", "thigh_stiffness",
                                           "shank_stiffness", "thigh_damping", "shank_damping"])


def patient_springs(patient, legs):
    """The kernel's springs for the packed ``patient`` (PATIENT) and true ``legs`` (2, LEG)."""
    if patient[_PAT.coupling] == BRACE_COUPLING:
        thigh_cuff, shank_cuff = patient[_PAT.thigh_cuff], patient[_PAT.shank_cuff]
        return BraceSprings(float(legs[0, L1]), float(legs[1, L1]), float(thigh_cuff * legs[0, L1]),
                            float(thigh_cuff * legs[1, L1]), float(shank_cuff * legs[0, L2]),
                            float(shank_cuff * legs[1, L2]), float(patient[_PAT.thigh_brace_stiffness]),
                            float(patient[_PAT.shank_brace_stiffness]), float(patient[_PAT.thigh_brace_damping]),
                            float(patient[_PAT.shank_brace_damping]))
    return JointSprings(float(patient[_PAT.hip_stiffness]), float(patient[_PAT.hip_damping]),
                        float(patient[_PAT.knee_stiffness]), float(patient[_PAT.knee_damping]))


def _is(typ, cls) -> bool:
    return getattr(typ, "instance_class", None) is cls


def springs_lanes(springs):
    """What :func:`patient_torques` takes: the joint springs as (stiffness, damping) quads, the braces as given."""
    raise NotImplementedError("compiled use only")


@overload(springs_lanes, inline="always")
def _springs_lanes(springs):
    if _is(springs, JointSprings):
        return lambda springs: zip_joints((springs.hip_stiffness, springs.hip_damping),
                                          (springs.knee_stiffness, springs.knee_damping))
    if _is(springs, BraceSprings):
        return lambda springs: springs
    raise types.TypingError("springs_lanes: JointSprings or BraceSprings")


def patient_torques(springs, q, qd, des, desd):
    """The active torque quad of all four joints from their angle, velocity and desired angle and velocity quads."""
    raise NotImplementedError("compiled use only")


@overload(patient_torques, inline="always")
def _patient_torques(springs, q, qd, des, desd):
    if _is(springs, BraceSprings):
        return lambda springs, q, qd, des, desd: _brace_quad(springs, q, qd, des, desd)
    return lambda springs, q, qd, des, desd: springs[0] * (des - q) + springs[1] * (desd - qd)


@numba.njit(cache=True, nogil=True, inline="always")
def _brace_quad(s, q, qd, des, desd):
    """The braces' torques leg by leg (:mod:`cogait.patient.brace_coupling`): not the hot path the joints' are."""
    right = brace_torque(lane(des, 0), lane(des, 2), lane(desd, 0), lane(desd, 2), lane(q, 0), lane(q, 2),
                         lane(qd, 0), lane(qd, 2), s.thigh_right, s.thigh_cuff_right, s.shank_cuff_right,
                         s.thigh_stiffness, s.shank_stiffness, s.thigh_damping, s.shank_damping)
    left = brace_torque(lane(des, 1), lane(des, 3), lane(desd, 1), lane(desd, 3), lane(q, 1), lane(q, 3),
                        lane(qd, 1), lane(qd, 3), s.thigh_left, s.thigh_cuff_left, s.shank_cuff_left,
                        s.thigh_stiffness, s.shank_stiffness, s.thigh_damping, s.shank_damping)
    return quad(right[0], left[0], right[1], left[1])
