"""Every packed array of the Skywalker, declared once (cogait.layout): the plant's state and parameters, what the
device measures, what it commands, the controller's state and parameters, and the recorded channels.

One leg's side of the split treadmill: its belt, its cam and its camera. SI units throughout; angles in rad.
"""

from __future__ import annotations

from cogait.layout import Layout

#: the gait phases of the planner (seed 002, Fig. 6), in the order the controller moves through them
PHASES = ("swing", "heel_strike", "stance", "toe_off")
SWING, HEEL_STRIKE, STANCE, TOE_OFF = range(len(PHASES))

#: the simulated world's state: the leg, the cam (which carries the treadmill: its drop is f(cam)), the belt, and
#: the torque the cam's drive gave over the last period (what its current says)
PLANT_STATE = Layout("skywalker_state", [
    ("hip", "rad"), ("knee", "rad"), ("hip_rate", "rad/s"), ("knee_rate", "rad/s"),
    ("cam", "rad"), ("cam_rate", "rad/s"), ("belt_position", "m"), ("belt_speed", "m/s"), ("cam_torque", "N m")])

#: the plant's scalars (the leg, its heel and toe, the contact and the cam's profile are arrays of their own)
PLANT = Layout("skywalker_plant", [
    ("top_z", "m"),  # the raised treadmill's surface, below the hip (negative)
    ("treadmill_mass", "kg"), ("cam_inertia", "kg m^2"), ("cam_damping", "N m s/rad"),
    ("belt_time_constant", "s"), ("knee_stop_stiffness", "N m/rad"), ("knee_stop_damping", "N m s/rad"),
    ("gravity", "m/s^2"), ("substeps", "1"), ("inclination", "rad")])

#: what the device measures each period: the heel marker (an idealised 1 kHz one), the encoders, the heel camera's
#: last delivered frame (its heel centre and the frame's mid-exposure stamp; NaN before the first), and the torque
#: the cam's drive gave over the last period (from its current: 0 while disabled or braked)
SENSORS = Layout("skywalker_sensors", [
    ("heel_x", "m"), ("heel_z", "m"), ("heel_vx", "m/s"), ("heel_vz", "m/s"),
    ("cam", "rad"), ("cam_rate", "rad/s"), ("belt_position", "m"), ("belt_speed", "m/s"),
    ("camera_x", "m"), ("camera_z", "m"), ("camera_t", "s"), ("cam_torque", "N m")])

#: the heel camera's frames in flight (cogait.devices.skywalker.heel_camera): the next frame's mid-exposure time,
#: up to CAMERA_SLOTS frames taken but not yet delivered (stamp, heel x, heel z, when it is delivered; stamp NaN =
#: free), and the last frame delivered
CAMERA_SLOTS = 4
CAMERA_STATE = Layout("skywalker_camera", [
    ("next_t", "s"),
    *[(f"{f}{i}", u) for i in range(CAMERA_SLOTS) for f, u in (("t", "s"), ("x", "m"), ("z", "m"), ("due", "s"))],
    ("delivered_t", "s"), ("delivered_x", "m"), ("delivered_z", "m")])
#: the heel camera: its frame rate and the delay from a frame's mid-exposure to its heel reaching the controller
#: (the tracked centre's noise is drawn by the caller, as the marker's is)
CAMERA = Layout("skywalker_camera_params", [("fps", "Hz"), ("latency", "s")])

#: the controller's estimate of the leg from the camera and the encoders (cogait.devices.skywalker.heel_estimate),
#: with the frame it last used
ESTIMATE_STATE = Layout("skywalker_estimate", [
    ("hip", "rad"), ("knee", "rad"), ("hip_rate", "rad/s"), ("knee_rate", "rad/s"), ("frame_t", "s")])
#: the estimator's parameters: on (1) or off (0: the controller sees the idealised marker), the share of a frame's
#: innovation taken into the position and into the rates, its model of the knee's extension stop, the damped
#: inverse's threshold and damping (cogait.models.cartesian) for the contact's rates and the wider one for a frame's
#: correction, the raised treadmill's surface, and how close to the surface a foot point counts as on it
ESTIMATOR = Layout("skywalker_estimator", [
    ("on", "1"), ("position_gain", "1"), ("rate_gain", "1"),
    ("knee_stop_stiffness", "N m/rad"), ("knee_stop_damping", "N m s/rad"),
    ("sigma_threshold", "m/rad"), ("damping_max", "m/rad"), ("correction_damping", "m/rad"), ("top_z", "m"),
    ("contact_tolerance", "m")])

#: what the controller commands each period: the cam motor's torque (at the cam) and the belt's speed
COMMAND = Layout("skywalker_command", [("cam_torque", "N m"), ("belt_speed", "m/s")])

#: the controller's own state: its phase, the stance plan (cogait.devices.skywalker.planner.PLAN's fields), the toe's
#: offset from the heel's plan once the toe is the contact point, the swing's cam plan, and the load observer's
#: estimate of the leg's push on the treadmill and the cam's rate it was last made from
CONTROLLER_STATE = Layout("skywalker_controller", [
    ("phase", "1"), ("phase_since", "s"),
    ("plan_t0", "s"), ("plan_x_h", "m"), ("plan_speed", "m/s"), ("plan_t_f", "s"),
    ("plan_a0", "m"), ("plan_a1", "m/s"), ("plan_a2", "m/s^2"), ("plan_a3", "m/s^3"), ("plan_a4", "m/s^4"),
    ("toe_dx", "m"), ("toe_dz", "m"),
    ("swing_t0", "s"), ("swing_cam0", "rad"), ("strikes", "1"), ("contact_vx", "m/s"),
    ("load", "N"), ("last_cam_rate", "rad/s")])

#: the controller's parameters (its model of the leg, heel, toe and cam are arrays of their own)
CONTROLLER = Layout("skywalker_controller_params", [
    ("b_heel", "1/s"), ("b_stance", "1/s"), ("b_toe", "1/s"),
    ("k_heel", "1/s^2"), ("k_stance", "1/s^2"), ("k_toe", "1/s^2"),
    ("heel_strike_s", "s"), ("toe_share", "1"), ("period", "s"),
    ("toe_off_x", "m"), ("stance_s", "s"), ("mid_rise", "m"), ("toe_off_rise", "m"),
    ("top_z", "m"), ("strike_cam", "rad"), ("lowered_cam", "rad"),
    ("lower_s", "s"), ("raise_s", "s"), ("raised_by_s", "s"), ("min_swing_s", "s"),
    ("contact_tolerance", "m"),
    ("treadmill_mass", "kg"), ("cam_inertia", "kg m^2"), ("cam_damping", "N m s/rad"), ("treadmill_damping", "N s/m"),
    ("force_gain", "1"),
    ("cam_kp", "1/s^2"), ("cam_kd", "1/s"),
    ("cam_torque_limit", "N m"), ("cam_speed_limit", "rad/s"), ("belt_speed_limit", "m/s"),
    ("sigma_threshold", "m/rad"), ("damping_max", "m/rad"), ("mass_cap", "kg"), ("preload", "N"),
    ("gravity", "m/s^2"), ("inclination", "rad")])

#: the recorded channels, one row per control period: the plant's state at the period's end (``time``), the
#: command, target and force the controller held over it, the heel the controller saw for that command, and the
#: leg's push on the treadmill as the controller's load observer read it then (over the period before)
CHANNELS = Layout("skywalker_channels", [
    ("time", "s"), ("hip", "rad"), ("knee", "rad"), ("hip_rate", "rad/s"), ("knee_rate", "rad/s"),
    ("heel_x", "m"), ("heel_z", "m"), ("toe_x", "m"), ("toe_z", "m"),
    ("surface_z", "m"), ("cam", "rad"), ("cam_rate", "rad/s"), ("belt_speed", "m/s"),
    ("heel_normal", "N"), ("heel_tangential", "N"), ("toe_normal", "N"), ("toe_tangential", "N"),
    ("cam_torque", "N m"), ("belt_command", "m/s"), ("cam_torque_asked", "N m"), ("belt_command_asked", "m/s"),
    ("phase", "1"), ("contact_x", "m"), ("contact_z", "m"), ("target_x", "m"), ("target_z", "m"),
    ("force_x", "N"), ("force_z", "N"), ("hip_disturbance", "N m"), ("knee_disturbance", "N m"),
    ("heel_x_seen", "m"), ("heel_z_seen", "m"), ("load_seen", "N")])
