"""``cogait skywalker track``: the JSON contract on a synthetic MJPG video, and bad input as one stderr line with
exit code 2 and nothing written."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from cogait.cli.main import main
from cogait.estimation.heel_marker import PinholeCamera
from cogait.estimation.heel_marker.heel_path import TreadmillHeelPath
from cogait.estimation.heel_marker.render import Scene, SyntheticVideo

FRAMES = 40


def _write_video(path, fps: float, n: int = FRAMES) -> SyntheticVideo:
    video = SyntheticVideo(PinholeCamera(fps_hz=fps), TreadmillHeelPath(), Scene(seed=21, supersample=2))
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (640, 480))
    assert writer.isOpened()  # the headless build writes MJPG in AVI
    for frame in video.frames(n):
        writer.write(frame)
    writer.release()
    return video


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    path = tmp_path_factory.mktemp("track") / "heel.avi"
    return path, _write_video(path, 30.0)


def test_track_json_contract(video, tmp_path, capsys):
    """Every frame has t_s at mid-exposure (k / fps + 5 ms) and x_m, z_m within 5 mm of the truth or null; the
    JSON carries fps_processed > 0, cogait_version, git_commit and the config, with the decoding's scale."""
    path, synthetic = video
    out = tmp_path / "track.json"
    assert main(["skywalker", "track", str(path), "--fov-deg", "60", "--distance-m", "1.10", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert {"cogait_version", "git_commit", "config", "frames", "fps_processed"} <= set(data)
    assert data["fps_processed"] > 0 and data["config"]["fps_from"] == "container"
    assert data["config"]["decode_scale"] == 2  # the seed's camera and marker: half size
    frames = data["frames"]
    assert len(frames) == FRAMES
    np.testing.assert_allclose([f["t_s"] for f in frames], np.arange(FRAMES) / 30.0 + 0.005, atol=1e-9)
    truth = np.column_stack(synthetic.truth_m(np.arange(FRAMES)))
    found = [(f, t) for f, t in zip(frames, truth, strict=True) if f["x_m"] is not None]
    assert all((f["z_m"] is None) == (f["x_m"] is None) for f in frames)
    assert len(found) >= FRAMES - 2  # the tracker's confirmation frames
    assert max(math.hypot(f["x_m"] - x, f["z_m"] - z) for f, (x, z) in found) <= 0.005


def test_container_frame_rate_sets_the_stamps(tmp_path):
    """A 25 fps container's frames are stamped k / 25 + exposure / 2."""
    path = tmp_path / "heel25.avi"
    _write_video(path, 25.0, n=6)
    out = tmp_path / "t.json"
    assert main(["skywalker", "track", str(path), "--json", str(out)]) == 0
    stamps = [f["t_s"] for f in json.loads(out.read_text())["frames"]]
    np.testing.assert_allclose(stamps, np.arange(6) / 25.0 + 0.005, atol=1e-9)


@pytest.mark.parametrize(("extra", "named"), [(["--fov-deg", "0"], "--fov-deg"), (["--fov-deg", "200"], "--fov-deg"),
                                              (["--distance-m", "-1"], "--distance-m"),
                                              (["--fps", "nan"], "--fps"), (["--exposure-ms", "50"], "--exposure-ms"),
                                              (["--decode-scale", "8"], "--decode-scale")])
def test_bad_options_exit_2_and_write_nothing(video, tmp_path, capsys, extra, named):
    """A bad option is one stderr line naming it, with what is allowed and the unit (the decoding's scale has none:
    the marker's radius it would leave, in px); exit 2; no JSON."""
    out = tmp_path / "t.json"
    assert main(["skywalker", "track", str(video[0]), *extra, "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0] and "allowed" in err[0]
    assert ("[" in err[0]) if named != "--decode-scale" else ("px in radius" in err[0])
    assert not out.exists()


@pytest.mark.parametrize("kind", ["missing", "not_a_video"])
def test_bad_video_exit_2_and_write_nothing(tmp_path, capfd, kind):
    """A missing file, or one OpenCV cannot open, is one stderr line naming VIDEO; exit 2; no JSON."""
    path = tmp_path / "heel.avi"
    if kind == "not_a_video":
        path.write_text("not a video\n")
    out = tmp_path / "t.json"
    assert main(["skywalker", "track", str(path), "--json", str(out)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "VIDEO" in err[0] and str(path) in err[0] and "allowed" in err[0]
    assert not out.exists()
