"""Every packed array of the exoskeleton's closed-loop walk, declared once (cogait.layout): the plant's scalars, the
feedback law's and what one step records per control period.

SI units throughout; angles in rad. Within a step the chain is rooted at the stance heel (body.biped_chain with
``pivot="heel"``) and its joints are those of :mod:`cogait.devices.exoskeleton.joints`; the orthosis's own joints
(:data:`~cogait.devices.exoskeleton.joints.PHYSICAL`) are named by role, stance leg then swing leg.
"""

from __future__ import annotations

from cogait.layout import Layout

#: the feedback laws the walk can run: eq. (18)'s H-infinity state feedback, or a computed-torque PD at the same
#: bandwidth (both inside the computed torque of section III)
LAWS = ("hinf", "computed_torque")
HINF, COMPUTED_TORQUE = range(len(LAWS))

#: the plant's scalars: gravity, the stance heel (the chain's root), how close to the ground a foot point counts
#: as on it (the rear toe's, at a step's start and in the controller's plan; the support polygon is the
#: contacts') and the swing heel as struck, how high the swing
#: heel must rise before its coming down counts as a heel strike, the rear toe's
#: contact's Baumgarte rate, how long the stance foot rolls on its heel to flat, and the foot's points in a foot
#: link's frame (cogait.devices.exoskeleton.body.foot_points)
PLANT = Layout("exoskeleton_plant", [
    ("gravity", "m/s^2"), ("root_x", "m"), ("root_z", "m"), ("contact_tolerance", "m"), ("strike_tolerance", "m"),
    ("heel_arm", "m"),
    ("contact_stiffness", "rad/s"), ("roll", "s"), ("heel_along", "m"), ("heel_forward", "m"), ("toe_along", "m"),
    ("toe_forward", "m"), ("foot_length", "m")])

#: the feet's contacts within a step: the rear toe pinned (1) or free (0), where it is pinned (while free, z is the
#: level a coming-down toe is caught at: the ground, or where it let go if that was below), the Baumgarte rate
#: that holds it there against the integrator's drift, the rear foot flat on the ground (1) or turning on its toe
#: (0) and its angle when flat; the stance foot's roll on its heel over the period (its angular acceleration, held:
#: prescribed, plant module docstring); whether the swing heel has risen enough for a heel strike
CONTACT = Layout("exoskeleton_contact", [("pinned", "1"), ("x", "m"), ("z", "m"), ("stiffness", "rad/s"),
                                         ("rear_flat", "1"), ("rear_angle", "rad"), ("root_acc", "rad/s^2"),
                                         ("heel_armed", "1")])

#: the feedback law's scalars (its arrays, the scheduling's directions and X(rho)'s basis, travel beside them)
LAW = Layout("exoskeleton_law", [("law", "1"), ("bandwidth", "rad/s"), ("parameters", "1"), ("basis_size", "1")])

#: the orthosis's joints by role, each quantity over them (stance hip, knee, ankle; swing hip, knee, ankle)
_ROLES = ("stance_hip", "stance_knee", "stance_ankle", "swing_hip", "swing_knee", "swing_ankle")

#: one control period of a step: the time since the step began, the chain's seven joint angles and rates, the
#: drives' torques at the orthosis's joints, the patient's, the disturbance's (as generalised forces on the
#: driven joints), the reference's physical angles, the ZMP, the support polygon's ends and the ZMP's margin, and
#: the ground's force on the rear toe and its moment about it while the rear foot stands
STEP_RECORD = Layout("exoskeleton_step_record", [
    ("t", "s"),
    *[(f"q{i}", "rad") for i in range(7)],
    *[(f"qd{i}", "rad/s") for i in range(7)],
    *[(f"drive_{r}", "N m") for r in _ROLES],
    *[(f"patient_{r}", "N m") for r in _ROLES],
    *[(f"disturbance_q{i}", "N m") for i in range(1, 7)],
    *[(f"reference_{r}", "rad") for r in _ROLES],
    ("zmp_x", "m"), ("support_back", "m"), ("support_front", "m"), ("zmp_margin", "m"),
    ("toe_force_x", "N"), ("toe_force_z", "N"), ("rear_moment", "N m")])

#: the legs, in the order of every per-leg field; the walk starts with the right leg standing
LEGS = ("left", "right")
_JOINTS = ("hip", "knee", "ankle")

#: what the device measures each period: each leg's joint angles and rates (the orthosis's encoders), the
#: interaction torque at each joint (the cuffs' force sensors: what the patient pushes with), each foot's contact
#: (1 where it is on the ground), and which leg stands (0 left, 1 right)
SENSORS = Layout("exoskeleton_sensors", [
    *[(f"{leg}_{j}", "rad") for leg in LEGS for j in _JOINTS],
    *[(f"{leg}_{j}_rate", "rad/s") for leg in LEGS for j in _JOINTS],
    *[(f"{leg}_{j}_interaction", "N m") for leg in LEGS for j in _JOINTS],
    *[(f"{leg}_contact", "1") for leg in LEGS],
    ("stance_leg", "1")])

#: what the controller commands each period: each leg's hip, knee and ankle drive torque
COMMAND = Layout("exoskeleton_command", [(f"{leg}_{j}", "N m") for leg in LEGS for j in _JOINTS])
