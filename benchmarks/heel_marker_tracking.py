"""Heel-marker tracking against the issue's goals: <= 0.5 mm RMS, never wrong, >= 1,000 frames/s on one core with
decoding.

    .venv/bin/python benchmarks/heel_marker_tracking.py [--frames 600] [--seed 0] [--out DIR]

Renders N synthetic 640 x 480 frames (seed 002's camera: 60 deg at 1.10 m, 30 Hz; 10 ms exposure; the heel at
1.25 m/s in stance and up to 2.7 m/s in swing, so 6-14 px of blur; sensor noise, drifting light, a textured
background and red distractors off the heel's track), writes them to video files (MJPG, a webcam's usual codec,
and raw I420, which costs almost nothing to decode), then decodes and tracks each file on one core
(cv2.setNumThreads(1), the process pinned to one CPU) and compares every fix with the truth at mid-exposure. The
MJPG file is tracked as `cogait skywalker track` tracks it by default (decoded at half size by libjpeg-turbo) and
at full size.
A second sequence adds occluders (bars in front of the marker's path) and reports its wrong and lost frames.

A fix is *wrong* when it lies more than 5 mm (2.5 px) from the truth; lost frames are counted apart. The frames/s
is the best of three passes (the machine may be shared), decoding included; decode alone and tracking alone
(frames already in memory) are printed beside it.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from cogait.estimation.heel_marker.camera import PinholeCamera
from cogait.estimation.heel_marker.heel_path import TreadmillHeelPath
from cogait.estimation.heel_marker.render import Occluder, RedBar, RedDisc, Scene, SyntheticVideo
from cogait.estimation.heel_marker.tracker import HeelMarkerTracker
from cogait.estimation.heel_marker.video import JpegFrames, track_capture

WRONG_M = 0.005
GOAL_RMS_M = 0.0005
GOAL_FPS = 1000.0
CODECS = ("MJPG", "I420")


def distractors(radius_px: float) -> tuple:
    """Red things off the heel's track: a bar, a disc twice the marker's size, a small dot, and two discs of the
    marker's own size far from the track, one of them appearing part-way."""
    return (RedBar(320, 300, 60, 12), RedBar(200, 170, 40, 10, angle_rad=0.8), RedDisc(250, 160, 2.0 * radius_px),
            RedDisc(420, 330, 5), RedDisc(100, 400, radius_px, first=40, last=400), RedDisc(560, 90, radius_px))


def occluders() -> tuple:
    """Bars in front of the marker's path: a vertical post across the whole track and a horizontal rail grazing the
    stance line."""
    return Occluder(380, 0, 388, 480), Occluder(200, 262, 260, 268)


def render(camera: PinholeCamera, scene: Scene, n: int) -> tuple[list[np.ndarray], np.ndarray]:
    video = SyntheticVideo(camera, TreadmillHeelPath(), scene)
    frames = list(video.frames(n))
    truth = np.column_stack(video.truth_m(np.arange(n)))
    return frames, truth


def write(frames: list[np.ndarray], path: Path, codec: str, fps: float) -> None:
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*codec), fps, (w, h))
    if not writer.isOpened():
        raise SystemExit(f"this OpenCV build cannot write {codec} to {path}")
    if codec == "MJPG":
        writer.set(cv2.VIDEOWRITER_PROP_QUALITY, 95)
    for frame in frames:
        writer.write(frame)
    writer.release()


def open_one_thread(path: Path) -> cv2.VideoCapture:
    capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, [cv2.CAP_PROP_N_THREADS, 1])
    if not capture.isOpened():
        raise SystemExit(f"cannot open {path}")
    return capture


def errors(fixes, truth: np.ndarray) -> tuple[np.ndarray, int]:
    """Errors [m] of the frames with a fix, and the number of lost frames."""
    found = [(k, f) for k, f in enumerate(fixes) if f is not None]
    if not found:
        return np.array([]), len(fixes)
    idx = np.array([k for k, _ in found])
    xz = np.array([(f.x_m, f.z_m) for _, f in found])
    return np.hypot(*(xz - truth[idx]).T), len(fixes) - len(found)


def decode_rate(path: Path, scale: int) -> float:
    """Frames/s of decoding alone, as track_capture decodes at ``scale`` (libjpeg-turbo by packet for MJPG at
    scale > 1, else OpenCV)."""
    capture = open_one_thread(path)
    jpeg = JpegFrames.open(capture, scale) if scale > 1 else None
    read = capture.read if jpeg is None else jpeg.read
    start, n = time.perf_counter(), 0
    while read()[0]:
        n += 1
    capture.release()
    return n / (time.perf_counter() - start)


def track_rate(frames: list[np.ndarray], camera: PinholeCamera) -> float:
    tracker = HeelMarkerTracker(camera)
    start = time.perf_counter()
    for frame in frames:
        tracker.update(frame)
    return len(frames) / (time.perf_counter() - start)


def report(label: str, err: np.ndarray, lost: int, n: int) -> str:
    rms = math.sqrt(float(np.mean(err ** 2))) if err.size else math.nan
    worst = float(err.max()) if err.size else math.nan
    wrong = int(np.sum(err > WRONG_M))
    return (f"  {label:<28} RMS {rms * 1e3:6.3f} mm (goal <= {GOAL_RMS_M * 1e3:.1f})  max {worst * 1e3:6.3f} mm  "
            f"wrong {wrong} (goal 0)  lost {lost}/{n}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=600)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="keep the videos in this folder")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    camera = PinholeCamera()
    radius_px = camera.length_px(Scene().marker_radius_m)
    print(f"camera: {camera.width_px}x{camera.height_px} px, {math.degrees(camera.fov_rad):g} deg at "
          f"{camera.distance_m:g} m ({camera.metres_per_px * 1e3:.2f} mm/px, marker radius {radius_px:.1f} px), "
          f"{camera.fps_hz:g} Hz, exposure {camera.exposure_s * 1e3:g} ms; {args.frames} frames")
    start = time.perf_counter()
    frames, truth = render(camera, Scene(seed=args.seed, distractors=distractors(radius_px)), args.frames)
    hidden, hidden_truth = render(camera, Scene(seed=args.seed + 1, distractors=distractors(radius_px),
                                                occluders=occluders()), args.frames)
    print(f"rendered 2 x {args.frames} frames in {time.perf_counter() - start:.1f} s")
    speeds = TreadmillHeelPath().speed_m_s(camera.frame_time_s(np.arange(args.frames)))
    print(f"heel speed {speeds.min():.2f}-{speeds.max():.2f} m/s: blur {camera.length_px(speeds.min()) * 0.01:.1f}-"
          f"{camera.length_px(speeds.max()) * camera.exposure_s:.1f} px")

    tracker = HeelMarkerTracker(camera)
    err, lost = errors([tracker.update(f) for f in frames], truth)
    print("accuracy (frames in memory, no codec):")
    print(report("noise, drift, blur, distr.", err, lost, args.frames))
    tracker = HeelMarkerTracker(camera)
    err, lost = errors([tracker.update(f) for f in hidden], hidden_truth)
    print(report("+ occluders", err, lost, args.frames))
    in_memory = max(track_rate(frames, camera) for _ in range(3))

    folder = args.out or Path(tempfile.mkdtemp(prefix="cogait-heel-"))
    folder.mkdir(parents=True, exist_ok=True)
    print(f"through a video file, decoded and tracked on one core (videos in {folder}):")
    for codec in CODECS:
        path = folder / f"heel_{codec.lower()}.avi"
        write(frames, path, codec, camera.fps_hz)
        hidden_path = folder / f"heel_{codec.lower()}_occluded.avi"
        write(hidden, hidden_path, codec, camera.fps_hz)
        print(f" {codec} ({path.stat().st_size / 1e6:.0f} MB):")
        # MJPG: the default (auto: half size for this camera) and full size beside it
        for scale in (("auto", 1) if codec == "MJPG" else ("auto",)):
            best = None
            for _ in range(3):
                capture = open_one_thread(path)
                tracked = track_capture(capture, camera, scale=scale)
                capture.release()
                if best is None or tracked.fps_processed > best.fps_processed:
                    best = tracked
            err, lost = errors(best.fixes, truth)
            capture = open_one_thread(hidden_path)
            hidden_tracked = track_capture(capture, camera, scale=scale)
            capture.release()
            hidden_err, hidden_lost = errors(hidden_tracked.fixes, hidden_truth)
            decode = max(decode_rate(path, best.decode_scale) for _ in range(2))
            size = "full size" if best.decode_scale == 1 else f"decoded at 1/{best.decode_scale} size"
            print(f"  {size}{' (the default)' if scale == 'auto' else ''}:")
            print(report("noise, drift, blur, distr.", err, lost, args.frames))
            print(report("+ occluders", hidden_err, hidden_lost, args.frames))
            verdict = "meets" if best.fps_processed >= GOAL_FPS else "misses"
            print(f"  decode + track {best.fps_processed:7.0f} frames/s (goal >= {GOAL_FPS:.0f}: {verdict}); "
                  f"decode alone {decode:.0f} frames/s; track alone (full size, in memory) {in_memory:.0f} frames/s")
    if args.out is None:
        for path in folder.iterdir():
            path.unlink()
        folder.rmdir()
    return 0


if __name__ == "__main__":
    sys.exit(main())
