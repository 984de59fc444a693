"""``simulate``: an offline Skywalker trial, stride by stride (a stride from one heel strike to the next), each
stride one call of the compiled loop (:func:`cogait.devices.skywalker.composition.run_stride`).

The trial starts at a heel strike with the leg at rest and its heel ``start_below_m`` below the heel-strike point
(Fig. 9a: "the leg is initially positioned lower than the desired point at heel-strike"), the treadmill under it.
Disturbances are torque pulses at hip and knee, each timed from its stride's heel strike (Fig. 9b).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cogait.devices.events import EventLog
from cogait.devices.skywalker.cam import drop
from cogait.devices.skywalker.channels import CHANNELS, CONTROLLER_STATE, HEEL_STRIKE, PLANT_STATE
from cogait.devices.skywalker.composition import EVENTS, STRIDE_MIN_S, run_stride
from cogait.devices.skywalker.config import Disturbance, Packed, SkywalkerConfig, flank_angle, pack
from cogait.devices.skywalker.heel_camera import initial_camera
from cogait.devices.skywalker.heel_estimate import initial_estimate
from cogait.devices.skywalker.planner import write_plan
from cogait.models.link_point import jacobian, point_inverse_kinematics
from cogait.units import GRAVITY_M_S2

_S = PLANT_STATE.ix

#: the longest a stride may take before the trial calls it a failure to strike [s]
STRIDE_LIMIT_S = 4.0
#: room in the event log per stride (a heel that chatters on the belt logs many; the log keeps count of any lost)
EVENTS_PER_STRIDE = 512


@dataclass
class Run:
    """What a trial produced: the channels (one row per period), the events, the strides' start times (each a heel
    strike; the last stride's end is the last row), whether every stride ended in a heel strike, the trial's wall
    time (compilation apart, in ``compile_s``) and its packed arrays."""

    config: SkywalkerConfig
    rows: np.ndarray
    events: EventLog
    stride_starts: np.ndarray
    completed: bool
    wall_s: float
    packed: Packed
    compile_s: float = 0.0

    def to_json(self) -> dict:
        """The trial's metrics (cogait.devices.skywalker.metrics), JSON-ready."""
        from cogait.devices.skywalker.metrics import trial_metrics

        return trial_metrics(self)

    def save(self, path) -> None:
        """The channels (with their names and units) and the events as an .npz file."""
        np.savez(path, rows=self.rows, channels=np.array(CHANNELS.names), units=np.array(CHANNELS.units),
                 events=self.events.rows, event_names=np.array(self.events.events.names),
                 stride_starts=self.stride_starts)

    def plot(self, folder) -> list:
        """The trial's figures (cogait.devices.skywalker.figures) into ``folder``; their paths."""
        from cogait.devices.skywalker.figures import trial_figures

        return trial_figures(self, folder)


def initial_state(config: SkywalkerConfig, packed: Packed, start_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(plant state, controller state) at the first heel strike (see the module docstring), which is at
    ``start_s`` [s] on the controller's clock (a side of the Device that starts later: its stance plan and phase
    begin there)."""
    geometry, shape = config.the_geometry, config.shape
    heel_z = geometry.strike_z_m - config.start_below_m
    # out of reach (the paper geometry's heel-strike point is), the leg starts at the nearest point it reaches
    x_h = config.first_strike_x_m
    q1, q2, _ = point_inverse_kinematics(x_h, heel_z, 1.0, packed.heel)
    cam = flank_angle(packed.profile, geometry.strike_drop_m + config.start_below_m)
    # the heel already going back with the belt, as it does once it has landed
    speed = shape.speed_m_s(x_h)
    rates = np.linalg.lstsq(jacobian(np.array([q1, q2]), packed.heel), [-speed, 0.0], rcond=None)[0]
    # the cam's drive holding the treadmill still with nothing on it: the load observer's first reading is 0
    hold = -config.hardware.treadmill_mass_kg * GRAVITY_M_S2 * drop(cam, packed.profile)[1]
    state = PLANT_STATE.pack(hip=q1, knee=q2, hip_rate=rates[0], knee_rate=rates[1], cam=cam, cam_rate=0.0,
                             belt_position=0.0, belt_speed=speed, cam_torque=hold)
    cs = CONTROLLER_STATE.zeros()
    ix = CONTROLLER_STATE.ix
    cs[ix.phase] = HEEL_STRIKE
    cs[ix.phase_since] = start_s
    cs[ix.strikes] = 1.0
    cs[ix.contact_vx] = -speed
    write_plan(cs[ix.plan_t0:ix.plan_a4 + 1], start_s, x_h, geometry.strike_z_m, shape.toe_off_x_m,
               shape.stance_s, shape.mid_rise_m, shape.toe_off_rise_m)
    return state, cs


def stride_noise(rng: np.random.Generator, config: SkywalkerConfig) -> np.ndarray:
    """One stride's sensor noise, drawn at its start: (STRIDE_LIMIT_S of periods, 6), each period's marker (x, z
    [m], vx, vz [m/s]) and camera frame (x, z [m]) at the config's sizes (run_stride's ``noise``)."""
    scale = np.array([config.marker_noise_m, config.marker_noise_m, config.marker_rate_noise_m_s,
                      config.marker_rate_noise_m_s, config.camera.noise_m, config.camera.noise_m])
    return rng.standard_normal((int(round(STRIDE_LIMIT_S / config.period_s)), 6)) * scale


def stride_pulses(disturbances: tuple[Disturbance, ...], stride: int, start_s: float) -> np.ndarray:
    """The pulses of stride ``stride`` (1 = the first), whose heel strike was at ``start_s``: rows (start [s], end
    [s], hip [N m], knee [N m]) in absolute times (run_stride's ``pulses``: a pulse may outlast its stride)."""
    return np.array([[start_s + d.t_s, start_s + d.t_s + d.duration_s, d.hip_nm, d.knee_nm]
                     for d in disturbances if d.stride == stride]).reshape(-1, 4)


def simulate(config: SkywalkerConfig, disturbances: tuple[Disturbance, ...] | None = None) -> Run:
    """Run ``config.strides`` strides (fewer when a stride fails to end in a heel strike within STRIDE_LIMIT_S) under
    ``disturbances`` (the config's when None). The compiled loop's first call (numba's compilation, or its cache's
    load) is timed apart, as :attr:`Run.compile_s`."""
    disturbances = config.disturbances if disturbances is None else disturbances
    packed = pack(config)
    compile_s = _warm_up(config, packed)
    started = time.perf_counter()
    state, cs = initial_state(config, packed)
    dt = config.period_s
    limit = int(round(STRIDE_LIMIT_S / dt))
    rng = np.random.default_rng(config.seed)
    cam, est, ring = tracking_state(config, state)
    log = EVENTS.log(EVENTS_PER_STRIDE * config.strides)
    count = 0
    chunks, starts = [], [0.0]
    k0, completed = 0, True
    pulses = np.zeros((0, 4))
    for stride in range(1, config.strides + 1):
        # each pulse timed from its own stride's heel strike (absolute times: a pulse may outlast its stride)
        start = starts[-1]
        pulses = np.vstack([pulses, stride_pulses(disturbances, stride, start)])
        noise = stride_noise(rng, config)
        rows = CHANNELS.zeros(limit)
        n, count, struck, strike_s = run_stride(state, cs, k0, dt, limit, noise, pulses, packed.leg, packed.heel,
                                                packed.toe, packed.contact, packed.profile, packed.plant,
                                                packed.controller, packed.leg, packed.heel, packed.toe,
                                                packed.profile, cam, packed.camera, est, ring, packed.estimator, rows,
                                                log, count, start + STRIDE_MIN_S)
        chunks.append(rows[:n].copy())
        k0 += n
        if not struck:
            completed = False
            break
        starts.append(float(strike_s))  # the next stride starts at this heel strike's refined time
    return Run(config, np.concatenate(chunks), EventLog.of(EVENTS, log, count), np.array(starts[:-1] if completed
               else starts), completed, time.perf_counter() - started, packed, compile_s)

def tracking_state(config: SkywalkerConfig, state: np.ndarray,
                   start_s: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(camera state, estimate, its ring of past angles) at the trial's start, ``start_s`` [s], from the plant's
    ``state``: the first frame then, the estimate at the known starting posture
    (cogait.devices.skywalker.heel_estimate)."""
    camera = config.camera
    history = int(math.ceil((camera.latency_s + 2.0 / camera.fps_hz) / config.period_s)) + 4
    est, ring = initial_estimate(state[[_S.hip, _S.knee, _S.hip_rate, _S.knee_rate]], history)
    return initial_camera(start_s), est, ring


def _warm_up(config: SkywalkerConfig, packed: Packed) -> float:
    """Seconds that one period of the compiled loop takes on copies of the trial's arrays (its compilation)."""
    started = time.perf_counter()
    state, cs = initial_state(config, packed)
    cam, est, ring = tracking_state(config, state)
    run_stride(state, cs, 0, config.period_s, 1, np.zeros((1, 6)), np.zeros((0, 4)), packed.leg, packed.heel,
               packed.toe, packed.contact, packed.profile, packed.plant, packed.controller, packed.leg, packed.heel,
               packed.toe, packed.profile, cam, packed.camera, est, ring, packed.estimator, CHANNELS.zeros(1),
               EVENTS.log(4), 0, STRIDE_MIN_S)
    return time.perf_counter() - started

