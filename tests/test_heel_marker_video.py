"""Decoding a video for the heel-marker tracker (cogait.estimation.heel_marker.video): an MJPG file decoded at a
smaller size by libjpeg's DCT scaling tracks as the full size does, its fixes in the source's pixels, and a packet
that does not decode is a lost frame."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import simplejpeg

from cogait.estimation.heel_marker import PinholeCamera
from cogait.estimation.heel_marker.heel_path import TreadmillHeelPath
from cogait.estimation.heel_marker.render import RedBar, RedDisc, Scene, SyntheticVideo
from cogait.estimation.heel_marker.video import decode_scale, open_source, track_capture

FRAMES = 120
CAMERA = PinholeCamera()


@pytest.fixture(scope="module")
def mjpg(tmp_path_factory):
    """A cluttered gait sequence in an MJPG file (quality 95), and its truth [m]."""
    radius = CAMERA.length_px(0.020)
    scene = Scene(seed=5, supersample=2, distractors=(RedBar(320, 292, 60, 12), RedDisc(250, 160, 2.0 * radius),
                                                      RedDisc(560, 90, radius)))
    video = SyntheticVideo(CAMERA, TreadmillHeelPath(), scene)
    path = tmp_path_factory.mktemp("video") / "heel.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), CAMERA.fps_hz, (640, 480))
    writer.set(cv2.VIDEOWRITER_PROP_QUALITY, 95)
    for frame in video.frames(FRAMES):
        writer.write(frame)
    writer.release()
    return path, video, np.column_stack(video.truth_m(np.arange(FRAMES)))


def _tracked(path, scale):
    capture = open_source(str(path))
    try:
        return track_capture(capture, CAMERA, scale=scale)
    finally:
        capture.release()


def test_half_size_decoding_tracks_as_the_full_size_does_in_the_source_s_pixels(mjpg):
    """Decoded at half size (the seed's camera's default) and at full size, the fixes are within 0.5 mm RMS of the
    truth, none wrong (> 5 mm), few lost, and the half size's fixes, in the source's pixels, are unbiased to 0.15 px
    (a block's centre put at its corner, not its middle, would be 0.5 px off)."""
    path, video, truth = mjpg
    for scale, expected in (("auto", 2), (1, 1)):
        tracked = _tracked(path, scale)
        assert tracked.decode_scale == expected and len(tracked.fixes) == FRAMES
        found = [(k, f) for k, f in enumerate(tracked.fixes) if f is not None]
        assert len(found) >= FRAMES - 6  # the confirmation, and the marker crossing the red bar
        err = np.array([math.hypot(f.x_m - truth[k, 0], f.z_m - truth[k, 1]) for k, f in found])
        assert math.sqrt(np.mean(err ** 2)) <= 0.0005 and err.max() <= 0.005
        u_true, v_true = CAMERA.world_to_pixel(truth[:, 0], truth[:, 1])
        bias = np.mean([(f.u_px - u_true[k], f.v_px - v_true[k]) for k, f in found], axis=0)
        assert np.all(np.abs(bias) <= 0.15), bias


@pytest.mark.parametrize("width, principal", [(640, None), (641, None), (640, (300.25, 250.75))])
def test_a_camera_decoded_smaller_sees_each_point_at_its_block_s_mean(width, principal):
    """decoded_at(s): a world point's decoded pixel is (source pixel - (s - 1) / 2) / s, the centre of the s x s
    block whose mean the decoded pixel is; the image ceil(W / s) wide."""
    camera = PinholeCamera(width_px=width, principal_u_px=principal and principal[0],
                           principal_v_px=principal and principal[1])
    x, z = np.array([-0.3, 0.0, 0.21]), np.array([0.1, -0.05, 0.0])
    u, v = camera.world_to_pixel(x, z)
    for s in (2, 4, 8):
        small = camera.decoded_at(s)
        assert small.width_px == -(-width // s) and small.height_px == -(-480 // s)
        us, vs = small.world_to_pixel(x, z)
        np.testing.assert_allclose(us, (u - 0.5 * (s - 1)) / s, atol=1e-9)
        np.testing.assert_allclose(vs, (v - 0.5 * (s - 1)) / s, atol=1e-9)
    assert camera.decoded_at(1) is camera


def test_the_decoding_is_the_smallest_that_keeps_the_marker_large_enough():
    """The seed's camera and marker (10 px radius): half size; an 8 mm marker (4 px): full size; a 2560 px wide
    camera (40 px): an eighth."""
    assert decode_scale(CAMERA, 0.020) == 2
    assert decode_scale(CAMERA, 0.008) == 1
    assert decode_scale(PinholeCamera(width_px=2560, height_px=1920), 0.020) == 8


class _Packets:
    """A capture that gives an MJPG file's packets as OpenCV's does once CAP_PROP_FORMAT is -1."""

    def __init__(self, packets):
        self.packets = list(packets)
        self.raw = False

    def getBackendName(self):  # noqa: N802 - OpenCV's name
        return "FFMPEG"

    def get(self, prop):
        return float(cv2.VideoWriter_fourcc(*"MJPG")) if prop == cv2.CAP_PROP_FOURCC else 0.0

    def set(self, prop, value):
        self.raw = prop == cv2.CAP_PROP_FORMAT and value == -1
        return self.raw

    def read(self):
        assert self.raw, "a packet read before the capture was switched to packets"
        if not self.packets:
            return False, None
        return True, np.frombuffer(self.packets.pop(0), np.uint8).reshape(1, -1)


def test_a_packet_that_does_not_decode_is_a_lost_frame_and_the_track_goes_on(mjpg):
    """Packets that are not a JPEG, a JPEG cut short, or one of another size than the first give a lost frame each
    (never a guess or an error), the frames after them keep their indices and stamps, and the track is taken up
    again."""
    _, video, truth = mjpg
    frames = list(video.frames(30))
    packets = [simplejpeg.encode_jpeg(frame, quality=95, colorspace="BGR") for frame in frames]
    packets[0] = b"not a jpeg"
    packets[12] = packets[12][: len(packets[12]) // 2]
    packets[20] = simplejpeg.encode_jpeg(np.ascontiguousarray(frames[20][::2, ::2]), quality=95, colorspace="BGR")
    tracked = track_capture(_Packets(packets), CAMERA)
    assert tracked.decode_scale == 2 and len(tracked.fixes) == 30
    assert tracked.fixes[0] is None and tracked.fixes[12] is None and tracked.fixes[20] is None
    np.testing.assert_allclose(tracked.times_s, CAMERA.frame_time_s(np.arange(30)))
    found = [(k, f) for k, f in enumerate(tracked.fixes) if f is not None]
    assert [f.frame for _, f in found] == [k for k, _ in found]
    assert len(found) >= 24 and all(tracked.fixes[k] is not None for k in (*range(16, 20), *range(24, 30)))
    assert max(math.hypot(f.x_m - truth[k, 0], f.z_m - truth[k, 1]) for k, f in found) <= 0.005
