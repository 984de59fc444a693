"""The Lokomat's packed arrays, each declared once (:class:`cogait.layout.Layout`).

Joints are indexed [leg, joint]: leg 0 right, 1 left; joint 0 hip, 1 knee. The per-sample channels (what
the stride loop bins, the record keeps and the figures draw) are quantity-major over the four joints in
the order right hip, left hip, right knee, left knee: hips then knees, so that the fused kernel stores one
quantity of all four joints at once.
"""

from __future__ import annotations

from collections import namedtuple

from cogait.layout import Layout

LEGS = ("right", "left")
JOINT_NAMES = ("hip", "knee")
#: the four joints in the channels' order (the fused kernel's SIMD lanes)
JOINTS = ("right_hip", "left_hip", "right_knee", "left_knee")
#: the four joints in the result arrays' order (T, 4): each leg's hip and knee together
RESULT_JOINTS = ("right_hip", "right_knee", "left_hip", "left_knee")


def joint_name(leg: int, joint: int) -> str:
    """'right_hip' for leg 0, joint 0, and so on."""
    return f"{LEGS[leg]}_{JOINT_NAMES[joint]}"


#: the simulated world's read-only arrays: the true orthosis + patient legs (2, LEG), the drives (2 joints, DRIVE),
#: the joint friction (2 joints, JOINT_FRICTION), the patient (PATIENT) and the treadmill load (TREADMILL)
World = namedtuple("World", ["legs", "drives", "friction", "patient", "treadmill"])
#: what the controller knows: its gains (2 joints, CONTROLLER) and its model of the legs (LEG), of the drives
#: (2 joints, DRIVE) and of the treadmill load (TREADMILL)
ControllerModel = namedtuple("ControllerModel", ["gains", "model_leg", "model_drives", "model_treadmill"])
#: the sensors' noise (SENSOR_NOISE), the normal quantile table and the trial's noise key ((1,) uint64)
Sensors = namedtuple("Sensors", ["sigma", "noise_table", "noise_key"])
#: the sensors' 1-sigma white noise
SENSOR_NOISE = Layout("sensor_noise", [("angle", "rad"), ("force", "N")])

#: the plant's state per joint (true orthosis + leg): angle and angular velocity
PLANT_STATE = Layout("plant_state", [("angle", "rad"), ("velocity", "rad/s")])

#: the controller's state per joint: the last measured angle, the filtered velocity, the force loop's integral
CONTROLLER_STATE = Layout("controller_state", [("previous_angle", "rad"), ("velocity", "rad/s"),
                                               ("force_integral", "N m s")])

#: the sensors' held reading per joint: the force sensor's last drive torque (the impedance loop's feedback)
SENSOR_STATE = Layout("sensor_state", [("drive_torque", "N m")])

#: the controller's parameters per joint (PD control reads kp and kd, impedance control the next five; both the last)
CONTROLLER = Layout("controller", [
    ("kp", "A/rad"), ("kd", "A s/rad"),                                        # eq. (2)
    ("stiffness", "N m/rad"), ("damping", "N m s/rad"), ("force_kp", ""), ("force_ki", "1/s"),  # eq. (17)
    ("feedforward", ""),                                                       # 1: model feedforward on
    ("velocity_alpha", ""),                                                    # the velocity filter's pole
])

#: what one sample gives per joint, for estimation, metrics and the record
QUANTITIES = (("angle", "rad"), ("reference", "rad"), ("active_torque", "N m"), ("measured_torque", "N m"))
SAMPLES = Layout.per_channel("samples", JOINTS, QUANTITIES, quantity_major=True)
#: the decimated record: sample time, then the samples' channels
RECORD = Layout.per_channel("record", JOINTS, QUANTITIES, head=[("time", "s")], quantity_major=True)



def _columns(quantity: str) -> tuple[tuple[int, int], tuple[int, int]]:
    return tuple(tuple(SAMPLES.index(f"{joint_name(leg, j)}_{quantity}") for j in range(2)) for leg in range(2))


#: the samples' column of one quantity, indexed [leg][joint]
ANGLE, REFERENCE, ACTIVE_TORQUE, MEASURED_TORQUE = (_columns(q) for q, _ in QUANTITIES)
