"""Decoding a video file or a live camera and tracking the heel marker in every frame.

Frame k of a source is stamped at mid-exposure, t0 + k / fps + exposure / 2 (:class:`PinholeCamera`), with fps the
container's (OpenCV's ``CAP_PROP_FPS``) or, when the container does not say, the caller's fallback. The camera's
image size is the video's: a field of view always spans the frame's full width.

An MJPG file (a webcam's usual codec) is read as its JPEG packets and decoded by libjpeg-turbo (simplejpeg), at
1/2, 1/4 or 1/8 of the frame's size where the marker stays at least :data:`MIN_DECODED_RADIUS_PX` in radius:
libjpeg's DCT scaling leaves out most of the inverse transform and the colour conversion, and the tracker reads a
quarter of the pixels. Why: decoding is most of the cost. On this project's 2-core host a 640 x 480 frame takes
0.9 ms at full size through FFmpeg (about 1,000 frames/s before any tracking), 0.7 ms at half size; at half size
the default camera's marker is 5 px in radius and is found to 0.15 mm RMS, against 0.09-0.14 mm at full size
(``benchmarks/heel_marker_tracking.py``). Fixes are always in the source's pixels. Other codecs, and cameras, are
decoded by OpenCV at full size.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from cogait.errors import ConfigError
from cogait.estimation.heel_marker.camera import PinholeCamera
from cogait.estimation.heel_marker.detector import MIN_MARKER_RADIUS_PX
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
#: the smallest marker radius a decoded image may have for a smaller decoding to be chosen [px] (the detector's
#: shape gates measure a disc: at 5 px the default camera's marker is found to 0.15 mm RMS)
MIN_DECODED_RADIUS_PX = 4.5
#: the scales libjpeg decodes at by leaving out DCT coefficients (1/scale of the size)
DECODE_SCALES = (1, 2, 4, 8)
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


def decode_scale(camera: PinholeCamera, marker_radius_m: float) -> int:
    """The smallest decoding of ``camera``'s JPEG frames (1/scale of their size) that keeps the marker of
    ``marker_radius_m`` at least :data:`MIN_DECODED_RADIUS_PX` in radius, and the image 16 px wide and high."""
    radius = camera.length_px(marker_radius_m)
    return max(s for s in DECODE_SCALES
               if s == 1 or (radius / s >= MIN_DECODED_RADIUS_PX and min(camera.width_px, camera.height_px) >= 16 * s))


def _fourcc(capture: cv2.VideoCapture) -> str:
    code = int(capture.get(cv2.CAP_PROP_FOURCC))
    return "".join(chr((code >> (8 * i)) & 0xFF) for i in range(4))


class JpegFrames:
    """An MJPG capture's frames, decoded from its packets by libjpeg-turbo at 1/``scale`` (BGR; None for a packet
    that does not decode). Each frame is written into the last one's array: the tracker keeps none."""

    def __init__(self, capture: cv2.VideoCapture, scale: int):
        import simplejpeg

        self._jpeg = simplejpeg
        self._capture = capture
        self._buffer = None
        self._source = None  # the frames' (height, width) [px], the first's
        self.scale = scale

    @staticmethod
    def open(capture: cv2.VideoCapture, scale: int) -> JpegFrames | None:
        """Frames by packet where ``capture`` is an MJPG file that gives its packets, else None (nothing read). A
        camera's driver (V4L2) has raw modes of its own, which this has not been tried on: FFmpeg's files only."""
        try:
            backend = capture.getBackendName()
        except (AttributeError, cv2.error):
            return None
        # progressive JPEG frames only: MJPA's and AVRN's packets may hold two interlaced fields, of half height
        if backend != "FFMPEG" or _fourcc(capture).upper() not in ("MJPG", "JPEG"):
            return None
        return JpegFrames(capture, scale) if capture.set(cv2.CAP_PROP_FORMAT, -1) else None

    def read(self) -> tuple[bool, np.ndarray | None]:
        ok, packet = self._capture.read()
        if not ok:
            return False, None
        data = packet.reshape(-1)
        try:
            height, width, _, _ = self._jpeg.decode_jpeg_header(data)
            if self._source is None:
                self._source = (height, width)
            elif (height, width) != self._source:  # a frame of another size: lost, not rescaled
                return True, None
            s = self.scale
            frame = self._jpeg.decode_jpeg(data, colorspace="BGR", fastdct=True, min_height=-(-height // s),
                                           min_width=-(-width // s), min_factor=s, buffer=self._buffer)
        except ValueError:  # not a JPEG, or a damaged one (libjpeg's warnings too: lost, never a guess)
            return True, None
        self._buffer = frame
        return True, frame


@dataclass(frozen=True)
class TrackedVideo:
    """Every frame's stamp and fix (None when lost), the camera they were computed with, the processing rate
    (frames per second of wall-clock time, decoding included) and the scale the frames were decoded at (1/scale of
    their size; the fixes are in the source's pixels all the same)."""

    camera: PinholeCamera
    times_s: tuple[float, ...]
    fixes: tuple[Fix | None, ...]
    fps_processed: float
    wall_s: float
    decode_scale: int = 1

    @property
    def lost(self) -> int:
        """Frames without a fix."""
        return sum(fix is None for fix in self.fixes)


def track_capture(capture: cv2.VideoCapture, camera: PinholeCamera, settings: TrackerSettings | None = None,
                  max_frames: int | None = None, scale: int | str = "auto") -> TrackedVideo:
    """Decode ``capture`` to its end (or ``max_frames``) and track every frame with ``camera`` (already matched to the
    source, see :func:`source_camera`). ``scale``: an MJPG file's frames are decoded at 1/scale of their size
    ("auto": :func:`decode_scale`; other sources at full size)."""
    settings = TrackerSettings() if settings is None else settings
    if scale != "auto" and scale not in DECODE_SCALES:
        raise ConfigError("decode_scale", scale, f"'auto' or one of {', '.join(map(str, DECODE_SCALES))}")
    wanted = decode_scale(camera, settings.marker_radius_m) if scale == "auto" else int(scale)
    radius = camera.length_px(settings.marker_radius_m)
    if radius / wanted < MIN_MARKER_RADIUS_PX:
        fits = [str(s) for s in DECODE_SCALES if radius / s >= MIN_MARKER_RADIUS_PX]
        raise ConfigError("decode_scale", scale, f"'auto' or one of {', '.join(fits)}: at 1/{wanted} size the "
                          f"marker would be {radius / wanted:.2f} px in radius, under the detector's "
                          f"{MIN_MARKER_RADIUS_PX:g}")
    jpeg = JpegFrames.open(capture, wanted) if wanted > 1 else None
    read = capture.read if jpeg is None else jpeg.read
    used = 1 if jpeg is None else wanted
    shift = 0.5 * (used - 1)
    times, fixes = [], []
    tracker = None
    start = time.perf_counter()
    k = 0
    while max_frames is None or k < max_frames:
        ok, frame = read()
        if not ok:
            break
        if tracker is None and frame is not None:
            # the decoded frame's size is the truth (a container or a camera driver can misreport it)
            height, width = frame.shape[0] * used, frame.shape[1] * used
            if abs(height - camera.height_px) >= used or abs(width - camera.width_px) >= used:
                camera = replace(camera, width_px=width, height_px=height)
            tracker = HeelMarkerTracker(camera.decoded_at(used), settings)
            for _ in range(k):  # the packets before this one, which did not decode
                tracker.miss()
        if frame is None:
            fix = None
            if tracker is not None:
                tracker.miss()
        else:
            fix = tracker.update(frame)
            if fix is not None and used > 1:
                fix = replace(fix, u_px=used * fix.u_px + shift, v_px=used * fix.v_px + shift)
        fixes.append(fix)
        times.append(float(camera.frame_time_s(k)))
        k += 1
    wall = time.perf_counter() - start
    rate = k / wall if wall > 0.0 else 0.0
    return TrackedVideo(camera=camera, times_s=tuple(times), fixes=tuple(fixes), fps_processed=rate, wall_s=wall,
                        decode_scale=used)
