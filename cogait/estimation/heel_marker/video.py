"""Decoding a video file or a live camera and tracking the heel marker in every frame.

Frame k of a source is stamped at mid-exposure, t0 + k / fps + exposure / 2 (:class:`PinholeCamera`), with fps the
container's (OpenCV's ``CAP_PROP_FPS``) or, when the container does not say, the caller's fallback. The camera's
image size is the video's: a field of view always spans the frame's full width.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

import cv2

from cogait.errors import ConfigError
from cogait.estimation.heel_marker.camera import PinholeCamera
from cogait.estimation.heel_marker.tracker import Fix, HeelMarkerTracker, TrackerSettings

# OpenCV's and FFmpeg's own warnings would break the CLI's one-line error policy; a source that cannot be opened is
# reported by the ConfigError below instead
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
os.environ.setdefault("OPENCV_LOG_LEVEL", "SILENT")
try:
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
except AttributeError:  # builds without the logging utilities
    pass

SOURCE_FIELD = "VIDEO"
_ALLOWED = "a video file OpenCV can decode, or a camera index (an integer >= 0)"


def camera_index(source: str) -> int | None:
    """The camera index ``source`` names ("0", "1", ...), or None for a file path. An existing file wins over an
    index of the same name."""
    text = str(source).strip()
    if text.isdigit() and not Path(source).exists():
        return int(text)
    return None


def open_source(source: str) -> cv2.VideoCapture:
    """An opened capture of ``source`` (a file path or a camera index); ConfigError naming VIDEO when the file is
    missing or a folder, or OpenCV cannot open it (or the camera)."""
    index = camera_index(source)
    if index is None:
        path = Path(source)
        if not path.exists():
            raise ConfigError(SOURCE_FIELD, str(source), f"{_ALLOWED} (no such file)")
        if path.is_dir():
            raise ConfigError(SOURCE_FIELD, str(source), f"{_ALLOWED} (this is a folder)")
        capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
        what = "OpenCV cannot open this file as a video"
    else:
        capture = cv2.VideoCapture(index)
        what = f"no camera {index} could be opened"
    if not capture.isOpened():
        capture.release()
        raise ConfigError(SOURCE_FIELD, str(source), f"{_ALLOWED} ({what})")
    return capture


def source_camera(capture: cv2.VideoCapture, camera: PinholeCamera, fallback_fps_hz: float) -> PinholeCamera:
    """``camera`` with the capture's image size and frame rate (``fallback_fps_hz`` when the container has none)."""
    fps = capture.get(cv2.CAP_PROP_FPS)
    width = int(round(capture.get(cv2.CAP_PROP_FRAME_WIDTH)))
    height = int(round(capture.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    changes = {"fps_hz": float(fps) if fps and fps > 0.0 and fps < 10_000.0 else float(fallback_fps_hz)}
    if width >= 16 and height >= 16:
        changes.update(width_px=width, height_px=height)
    # a container's rate can be faster than the exposure a user asked for: the exposure then fills the frame
    changes["exposure_s"] = min(camera.exposure_s, 1.0 / changes["fps_hz"])
    return replace(camera, **changes)


@dataclass(frozen=True)
class TrackedVideo:
    """Every frame's stamp and fix (None when lost), the camera they were computed with, and the processing rate
    (frames per second of wall-clock time, decoding included)."""

    camera: PinholeCamera
    times_s: tuple[float, ...]
    fixes: tuple[Fix | None, ...]
    fps_processed: float
    wall_s: float

    @property
    def lost(self) -> int:
        """Frames without a fix."""
        return sum(fix is None for fix in self.fixes)


def track_capture(capture: cv2.VideoCapture, camera: PinholeCamera, settings: TrackerSettings | None = None,
                  max_frames: int | None = None) -> TrackedVideo:
    """Decode ``capture`` to its end (or ``max_frames``) and track every frame with ``camera`` (already matched to the
    source, see :func:`source_camera`)."""
    settings = TrackerSettings() if settings is None else settings
    times, fixes = [], []
    tracker = None
    start = time.perf_counter()
    k = 0
    while max_frames is None or k < max_frames:
        ok, frame = capture.read()
        if not ok:
            break
        if tracker is None:
            # the decoded frame's size is the truth (a container or a camera driver can misreport it)
            if frame.shape[0] != camera.height_px or frame.shape[1] != camera.width_px:
                camera = replace(camera, width_px=frame.shape[1], height_px=frame.shape[0])
            tracker = HeelMarkerTracker(camera, settings)
        fixes.append(tracker.update(frame))
        times.append(float(camera.frame_time_s(k)))
        k += 1
    wall = time.perf_counter() - start
    rate = k / wall if wall > 0.0 else 0.0
    return TrackedVideo(camera=camera, times_s=tuple(times), fixes=tuple(fixes), fps_processed=rate, wall_s=wall)
