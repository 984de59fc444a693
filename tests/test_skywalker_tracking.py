"""The heel camera and the estimator behind ``--tracked`` (cogait.devices.skywalker.heel_camera, heel_estimate):
the frames' timing, the estimate of a free swing against the plant, and the closed gait on the camera beside the
idealised marker's."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cogait.cli.main import main
from cogait.devices.skywalker.channels import CAMERA, ESTIMATOR, PLANT, PLANT_STATE, SENSORS
from cogait.devices.skywalker.composition import EVENTS, sense
from cogait.devices.skywalker.config import HeelCamera, SkywalkerConfig, pack
from cogait.devices.skywalker.heel_camera import camera_step, initial_camera
from cogait.devices.skywalker.heel_estimate import correct, initial_estimate, propagate, seen
from cogait.devices.skywalker.plant import period
from cogait.devices.skywalker.simulate import simulate
from cogait.errors import ConfigError
from cogait.models.link_point import point_position

M, S = SENSORS.ix, PLANT_STATE.ix


def test_frames_are_stamped_on_the_cameras_clock_and_delivered_a_latency_later():
    """At 30 Hz with 50 ms latency on a 1 ms loop: no frame before 50 ms, then each frame's stamp is the first
    period at or after k/30 s and reaches the sensors 50 ms after it, carrying the heel of its own period."""
    camera = CAMERA.pack(fps=30.0, latency=0.05)
    cam = initial_camera(0.0)
    sensors = SENSORS.zeros()
    seen_stamps, heels = [], {}
    for k in range(400):
        t = k * 1e-3
        heels[round(t, 6)] = (t, -t)
        camera_step(t, t, -t, np.zeros(2), cam, camera, sensors)
        if k < 50:
            assert math.isnan(sensors[M.camera_t])
        elif not seen_stamps or sensors[M.camera_t] != seen_stamps[-1][0]:
            seen_stamps.append((sensors[M.camera_t], t))
            assert sensors[M.camera_x] == pytest.approx(sensors[M.camera_t]) and sensors[M.camera_z] == pytest.approx(
                -sensors[M.camera_t])
    stamps = np.array([s for s, _ in seen_stamps])
    expected = np.ceil(np.arange(len(stamps)) / 30.0 * 1000 - 1e-9) / 1000
    np.testing.assert_allclose(stamps, expected, atol=1e-12)
    np.testing.assert_allclose([arrived - s for s, arrived in seen_stamps], 0.05, atol=1.5e-3)


def _free_swing(estimate_error: np.ndarray, fps: float = 30.0, latency: float = 0.05, noise: float = 0.0005,
                periods: int = 800, seed: int = 0, first_frame_s: float = 0.0) -> np.ndarray:
    """The heel estimate's error [m] per period over a free swing (the treadmill out of reach), the estimate
    started ``estimate_error`` (hip, knee [rad]) off the truth and fed by the camera."""
    config = SkywalkerConfig(tracked=True, camera=HeelCamera(fps_hz=fps, latency_s=latency, noise_m=noise))
    p = pack(config)
    plant, estimator = p.plant.copy(), p.estimator.copy()
    plant[PLANT.ix.top_z] = estimator[ESTIMATOR.ix.top_z] = -5.0  # the treadmill out of the foot's reach
    state = PLANT_STATE.pack(hip=-0.35, knee=0.5, hip_rate=0.0, knee_rate=0.0, cam=0.8, cam_rate=0.0,
                             belt_position=0.0, belt_speed=1.0, cam_torque=0.0)
    est, ring = initial_estimate(state[[S.hip, S.knee, S.hip_rate, S.knee_rate]] + np.r_[estimate_error, 0, 0], 200)
    cam, sensors, log = initial_camera(first_frame_s), SENSORS.zeros(), EVENTS.log(64)
    rng = np.random.default_rng(seed)
    errors = []
    for k in range(periods):
        t = k * 1e-3
        sense(state, p.heel, np.zeros(4), sensors)
        x, z = point_position(state[S.hip], state[S.knee], p.heel)
        camera_step(t, x, z, rng.standard_normal(2) * noise, cam, p.camera, sensors)
        correct(t, 1e-3, k, sensors, est, ring, p.leg, p.heel, p.toe, p.profile, estimator, p.camera)
        seen(est, p.heel, sensors)
        errors.append(math.hypot(sensors[M.heel_x] - x, sensors[M.heel_z] - z))
        propagate(1e-3, k, sensors, est, ring, p.leg, p.heel, p.toe, p.profile, estimator)
        state = period(state, t, 1e-3, 0.0, 1.0, 0.0, 0.0, p.leg, p.heel, p.toe, p.contact, p.profile, plant, log,
                       0, k)[0]
    return np.array(errors)


def test_a_free_swings_estimate_converges_from_a_wrong_start_to_the_cameras_noise():
    """Started 0.05 rad off at hip and knee, the estimate of a free swing is within 0.5 mm of the true heel after
    0.3 s with noiseless frames (the model is the plant's leg: only the start was wrong), and within 2 mm RMS with
    the camera's 0.5 mm of noise, at 30 Hz and 50 ms late."""
    start = np.array([0.05, -0.05])
    assert _free_swing(start, noise=0.0)[300:].max() < 0.0005
    assert np.sqrt(np.mean(_free_swing(start)[300:] ** 2)) < 0.002


def test_without_a_camera_update_the_estimate_is_the_model_alone():
    """A camera whose first frame comes after the swing leaves a correct start to the model alone: the free leg's
    model (1 ms steps) and the plant's semi-implicit Euler (0.25 ms) agree to 1 mm over 0.8 s."""
    errors = _free_swing(np.zeros(2), noise=0.0, periods=800, first_frame_s=1.0)
    assert errors.max() < 0.001


@pytest.fixture(scope="module")
def gaits():
    """Ten strides under five draws of noise, on the idealised marker and on the camera."""
    return {tracked: [simulate(SkywalkerConfig(strides=10, seed=seed, tracked=tracked)).to_json() for seed in range(5)]
            for tracked in (False, True)}


def test_the_tracked_gait_walks_within_twice_the_idealised_stance_error(gaits):
    """On the 30 Hz camera fused with the encoders, every trial walks its ten strides and the median stance RMS is
    at most twice the idealised marker's (the issue's goal)."""
    tracked = gaits[True]
    assert all(m["completed"] for m in tracked)
    ratio = np.median([m["stance_rms_error_m"] for m in tracked]) / np.median(
        [m["stance_rms_error_m"] for m in gaits[False]])
    assert ratio <= 2.0, ratio


def test_simulate_tracked_reports_the_idealised_marker_beside(tmp_path):
    """`cogait skywalker simulate --tracked --json` writes the tracked trial's metrics with the idealised marker's
    beside them and the ratio of their stance errors."""
    out = tmp_path / "sim.json"
    assert main(["skywalker", "simulate", "--strides", "3", "--tracked", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["tracked"] and data["config"]["tracked"] is True
    assert not data["idealised_marker"]["tracked"]
    assert data["tracked_over_idealised_stance_rms"] == pytest.approx(
        data["stance_rms_error_m"] / data["idealised_marker"]["stance_rms_error_m"])


@pytest.mark.parametrize(("field", "value"), [("fps_hz", 0.0), ("latency_s", -0.01), ("noise_m", -1.0),
                                              ("position_gain", 1.5)])
def test_a_bad_camera_is_refused_with_its_field(field, value):
    """A camera rate, latency, noise or gain out of range: ConfigError naming the field."""
    with pytest.raises(ConfigError, match=field):
        HeelCamera(**{field: value})
