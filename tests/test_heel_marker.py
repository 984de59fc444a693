"""Heel-marker tracking (cogait.estimation.heel_marker): camera closed forms, sub-pixel detection, tracking accuracy
against the renderer's ground truth, and "lost" rather than wrong under occlusion and distractors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogait.errors import ConfigError
from cogait.estimation.heel_marker import DetectorSettings, HeelMarkerTracker, PinholeCamera, detect
from cogait.estimation.heel_marker.heel_path import TreadmillHeelPath
from cogait.estimation.heel_marker.render import Occluder, RedBar, RedDisc, Scene, SyntheticVideo, disc_coverage

WRONG_M = 0.005  # a fix farther than this from the truth is wrong (2.5 px at 2 mm/px)
CAMERA = PinholeCamera()
RADIUS_PX = CAMERA.length_px(0.020)
FRAMES = 120  # three gait cycles of TreadmillHeelPath at 30 Hz


def _track(video: SyntheticVideo, n: int, tracker: HeelMarkerTracker | None = None):
    """(fixes, truth [m], shape (n, 2)) of ``n`` frames."""
    tracker = tracker or HeelMarkerTracker(video.camera)
    fixes = [tracker.update(frame) for frame in video.frames(n)]
    truth = np.column_stack(video.truth_m(np.arange(n)))
    return fixes, truth


def _errors(fixes, truth) -> np.ndarray:
    return np.array([math.hypot(f.x_m - x, f.z_m - z) for f, (x, z) in zip(fixes, truth, strict=True)
                     if f is not None])


@pytest.fixture(scope="module")
def gait_run():
    """The gait path with noise, lighting drift and 10 ms blur, tracked."""
    return _track(SyntheticVideo(CAMERA, TreadmillHeelPath(), Scene(seed=11, supersample=3)), FRAMES)


def test_view_width_is_the_fov_closed_form():
    """At 1.10 m a 60 deg horizontal field of view covers 2 * 1.10 * tan(30 deg) = 1.27 m across 640 px."""
    assert CAMERA.view_width_m == pytest.approx(2.0 * 1.10 * math.tan(math.radians(30.0)), rel=1e-12)
    assert CAMERA.view_width_m == pytest.approx(1.27, abs=0.001)
    assert CAMERA.metres_per_px * 640 == pytest.approx(CAMERA.view_width_m, rel=1e-12)
    assert RADIUS_PX == pytest.approx(10.08, abs=0.01)  # the 20 mm marker is about 20 px across


def test_pixel_metre_round_trip_and_axes():
    """pixel_to_world inverts world_to_pixel; the axis point maps to the principal point; x grows right, z up."""
    cam = PinholeCamera(principal_u_px=321.7, principal_v_px=236.2, axis_x_m=0.4, axis_z_m=0.15, distance_m=1.3)
    rng = np.random.default_rng(0)
    x, z = rng.uniform(-1, 1, 50), rng.uniform(-1, 1, 50)
    back = cam.pixel_to_world(*cam.world_to_pixel(x, z))
    np.testing.assert_allclose(back, (x, z), atol=1e-12)
    assert np.allclose(cam.world_to_pixel(0.4, 0.15), (321.7, 236.2))
    u0, v0 = cam.world_to_pixel(0.4, 0.15)
    u1, v1 = cam.world_to_pixel(0.4 + 0.01, 0.15 + 0.01)
    assert u1 - u0 == pytest.approx(0.01 / cam.metres_per_px) and v1 - v0 == pytest.approx(-0.01 / cam.metres_per_px)


def test_frames_are_stamped_at_mid_exposure():
    """Frame k is stamped t0 + k / fps + exposure / 2."""
    cam = PinholeCamera(fps_hz=25.0, exposure_s=0.008)
    np.testing.assert_allclose(cam.frame_time_s(np.arange(4), t0_s=2.0), 2.0 + np.arange(4) / 25.0 + 0.004)


@pytest.mark.parametrize(("field", "value"), [("fov_rad", 0.0), ("fov_rad", math.pi), ("distance_m", -1.0),
                                              ("distance_m", 0.0), ("exposure_s", 0.05), ("width_px", 8),
                                              ("fps_hz", math.nan)])
def test_camera_rejects_bad_values(field, value):
    """A camera outside its domain raises ConfigError naming the field."""
    with pytest.raises(ConfigError, match=field):
        PinholeCamera(**{field: value})


def test_blurred_disc_keeps_its_area():
    """The renderer's coverage of a disc swept over 14 px sums to pi r^2 (blur moves coverage, never adds any)."""
    u = 50.0 + np.linspace(-7.0, 7.0, 29)
    cover = disc_coverage(u, np.full_like(u, 40.3), 10.0, (0, 0, 100, 80), 4)
    assert cover.sum() == pytest.approx(math.pi * 100.0, rel=2e-3)


def test_heel_path_spans_the_gait_speeds():
    """The synthetic heel moves at 1.25 m/s in stance, peaks at 2.7 m/s in swing, closes its cycle and has no jump
    in position or velocity (finite differences across toe-off and heel strike)."""
    path = TreadmillHeelPath()
    t = np.linspace(0.0, path.cycle_s, 20001)
    speed = path.speed_m_s(t)
    assert speed.max() == pytest.approx(2.7, rel=1e-3)
    assert speed[t < path.stance_s] == pytest.approx(1.25)
    np.testing.assert_allclose(path(0.0), path(path.cycle_s), atol=1e-12)
    h = 1e-6
    for event in (path.stance_s, path.cycle_s):
        before = (np.array(path(event - h)) - np.array(path(event - 2 * h))) / h
        after = (np.array(path(event + 2 * h)) - np.array(path(event + h))) / h
        np.testing.assert_allclose(before, after, atol=1e-3)


@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.25, 0.5), (0.5, 0.125), (0.75, 0.9), (0.33, 0.67)])
def test_static_marker_located_to_a_tenth_of_a_pixel(offset):
    """A still marker at sub-pixel positions, with 2 DN noise, drifting light and texture, is found within 0.1 px."""
    cam = PinholeCamera(exposure_s=0.0)
    u_true, v_true = 300.0 + offset[0], 200.0 + offset[1]
    x, z = cam.pixel_to_world(u_true, v_true)
    video = SyntheticVideo(cam, lambda t: (np.full(np.shape(t), x), np.full(np.shape(t), z)),
                           Scene(seed=int(offset[0] * 100)))
    settings = DetectorSettings(marker_radius_px=RADIUS_PX)
    for k in (0, 40):  # two lighting states
        found = detect(video.frame(k), settings)
        assert len(found) == 1
        assert math.hypot(found[0].u_px - u_true, found[0].v_px - v_true) <= 0.1


def test_gait_sequence_rms_within_half_a_millimetre(gait_run):
    """At gait speeds (6-14 px of 10 ms blur) with noise and lighting drift, the RMS error to the mid-exposure truth
    is <= 0.5 mm, no fix is wrong (> 5 mm), and only the confirmation frames are lost."""
    fixes, truth = gait_run
    speeds = TreadmillHeelPath().speed_m_s(CAMERA.frame_time_s(np.arange(FRAMES)))
    assert speeds.max() > 2.6 and np.sum(speeds > 1.2) > FRAMES // 2  # the claim covers the fast frames
    err = _errors(fixes, truth)
    assert math.sqrt(np.mean(err ** 2)) <= 0.0005
    assert np.sum(err > WRONG_M) == 0
    assert sum(f is None for f in fixes) <= 2
    assert all(f is not None for f in fixes[2:])


def _cluttered_scene(seed: int, occluders=()) -> Scene:
    return Scene(seed=seed, supersample=3, occluders=occluders,
                 distractors=(RedBar(320, 292, 60, 12), RedBar(200, 170, 40, 10, angle_rad=0.8),
                              RedDisc(250, 160, 2.0 * RADIUS_PX), RedDisc(420, 330, 5),
                              RedDisc(100, 400, RADIUS_PX, first=30, last=90), RedDisc(560, 90, RADIUS_PX)))


def test_distractors_and_occlusion_give_a_correct_position_or_lost():
    """Red things of the wrong size or shape, marker-sized discs off the track, a post and a rail in front of the
    marker: every fix is within 5 mm of the truth (the rest are lost), and most frames keep a fix."""
    scene = _cluttered_scene(5, occluders=(Occluder(380, 0, 388, 480), Occluder(200, 262, 260, 268)))
    fixes, truth = _track(SyntheticVideo(CAMERA, TreadmillHeelPath(), scene), FRAMES)
    err = _errors(fixes, truth)
    assert err.max() <= WRONG_M
    assert err.size >= 0.75 * FRAMES


def test_a_still_marker_sized_disc_is_never_acquired():
    """With the marker hidden for the whole sequence, a still red disc of the marker's size is never reported."""
    scene = _cluttered_scene(6, occluders=(Occluder(0, 150, 640, 330),))
    fixes, _ = _track(SyntheticVideo(CAMERA, TreadmillHeelPath(), scene), 30)
    assert all(f is None for f in fixes)


def test_lost_then_reacquired():
    """Hidden for 12 frames (longer than the coasting gap) the marker is lost, then re-acquired correctly."""
    scene = Scene(seed=7, supersample=3, occluders=(Occluder(0, 0, 640, 480, first=20, last=32),))
    fixes, truth = _track(SyntheticVideo(CAMERA, TreadmillHeelPath(), scene), 60)
    assert all(f is None for f in fixes[20:32])
    assert all(f is not None for f in fixes[36:])
    assert _errors(fixes, truth).max() <= WRONG_M


def test_wrong_shapes_are_not_markers():
    """A bar, a disc twice the size and a small dot pass no gate; the marker-sized disc beside them does."""
    scene = Scene(seed=8, distractors=(RedBar(320, 300, 60, 12), RedDisc(250, 160, 2.0 * RADIUS_PX),
                                       RedDisc(420, 330, 5), RedDisc(500, 100, RADIUS_PX)))
    video = SyntheticVideo(CAMERA, lambda t: (np.full(np.shape(t), 5.0), np.zeros(np.shape(t))), scene)
    found = detect(video.frame(0), DetectorSettings(marker_radius_px=RADIUS_PX))
    assert [(round(c.u_px), round(c.v_px)) for c in found] == [(500, 100)]
