"""``cogait skywalker track``: the heel marker's path from a side camera's video (seed 002, Fig. 5).

    cogait skywalker track VIDEO [--fov-deg 60 --distance-m 1.10] --json track.json

VIDEO is a video file or a camera index ("0"). Every frame is stamped at mid-exposure, t = k / fps + exposure / 2,
with fps the container's (``--fps`` when it has none). ``--json`` writes one object per frame, ``t_s`` always and
``x_m``, ``z_m`` (world metres in the marker plane; null where the marker is lost), plus ``fps_processed``
(frames per second of processing, decoding included) and cogait's version, the git commit and the config. An MJPG
file's frames are decoded at a half or less of their size where the marker stays large enough
(``--decode-scale``; see ``cogait.estimation.heel_marker.video``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cogait.cli.parsing import JsonOutput, check_output_paths, finite_float, int_at_least
from cogait.errors import ConfigError
from cogait.units import RAD_PER_DEG

#: frames read from a live camera when --max-frames is not given (10 s at 30 Hz)
CAMERA_DEFAULT_FRAMES = 300

#: PinholeCamera field -> (option, factor from SI to the option's unit, the option's unit), for error messages
_OPTION_OF_FIELD = {"fov_rad": ("--fov-deg", 1.0 / RAD_PER_DEG, "deg"), "distance_m": ("--distance-m", 1.0, "m"),
                    "fps_hz": ("--fps", 1.0, "Hz"), "exposure_s": ("--exposure-ms", 1e3, "ms"),
                    "axis_x_m": ("--axis-x-m", 1.0, "m"), "axis_z_m": ("--axis-z-m", 1.0, "m")}


def _fov_deg(text: str) -> float:
    value = finite_float("--fov-deg", "deg")(text)
    if not 0.0 < value < 180.0:
        raise argparse.ArgumentTypeError(str(ConfigError("--fov-deg", text, "a number in (0, 180), both open",
                                                         "deg")))
    return value


_fov_deg.__name__ = "fov_deg"


def register(verbs) -> None:
    """Adds the ``track`` verb to ``cogait skywalker``."""
    p = verbs.add_parser("track", help="track the red heel marker in a video file or a camera",
                         description="Track the red circular heel marker (about 20 mm radius, seed 002) in every "
                                     "frame of a side camera's video; lost frames are null, never a guess.")
    p.add_argument("video", metavar="VIDEO", help="a video file OpenCV can decode, or a camera index (e.g. 0)")
    p.add_argument("--fov-deg", type=_fov_deg, default=60.0, metavar="DEG",
                   help="the camera's horizontal field of view, across the frame's width (default: 60, seed 002)")
    p.add_argument("--distance-m", type=finite_float("--distance-m", "m", positive=True), default=1.10,
                   metavar="M", help="camera to marker plane (default: 1.10, seed 002)")
    p.add_argument("--fps", type=finite_float("--fps", "Hz", positive=True), default=30.0, metavar="HZ",
                   help="frame rate when the container does not give one (default: 30, seed 002)")
    p.add_argument("--exposure-ms", type=finite_float("--exposure-ms", "ms", nonnegative=True), default=10.0,
                   metavar="MS", help="exposure time; frames are stamped at its middle (default: 10)")
    p.add_argument("--marker-radius-mm", type=finite_float("--marker-radius-mm", "mm", positive=True),
                   default=20.0, metavar="MM", help="the marker's radius (default: 20, seed 002)")
    p.add_argument("--axis-x-m", type=finite_float("--axis-x-m", "m"), default=0.0, metavar="M",
                   help="world x where the optical axis meets the marker plane (default: 0)")
    p.add_argument("--axis-z-m", type=finite_float("--axis-z-m", "m"), default=0.0, metavar="M",
                   help="world z where the optical axis meets the marker plane (default: 0)")
    p.add_argument("--decode-scale", choices=("auto", "1", "2", "4", "8"), default="auto",
                   help="decode an MJPG file's frames at 1/N of their size (libjpeg's DCT scaling; the fixes stay in "
                        "the source's pixels); auto: the smallest that keeps the marker 4.5 px in radius (default)")
    p.add_argument("--max-frames", type=int_at_least("--max-frames", 1, "frames"), default=None, metavar="N",
                   help=f"stop after N frames (default: the whole file; {CAMERA_DEFAULT_FRAMES} from a camera)")
    p.add_argument("--json", type=Path, default=None, metavar="PATH",
                   help="write every frame's t_s, x_m, z_m with fps_processed, cogait's version, the git commit "
                        "and the config ('-': to standard output, the summary then on stderr)")
    p.set_defaults(handler=run_track)


def build_camera(args: argparse.Namespace):
    """The PinholeCamera the options describe (the video's size and rate come later); ConfigError names the
    option."""
    from cogait.estimation.heel_marker.camera import PinholeCamera

    try:
        return PinholeCamera(fov_rad=args.fov_deg * RAD_PER_DEG, distance_m=args.distance_m, fps_hz=args.fps,
                             exposure_s=args.exposure_ms * 1e-3, axis_x_m=args.axis_x_m, axis_z_m=args.axis_z_m)
    except ConfigError as e:
        if e.field not in _OPTION_OF_FIELD:
            raise
        option, factor, unit = _OPTION_OF_FIELD[e.field]
        allowed = e.allowed
        if e.field == "exposure_s":
            allowed = f"at most one frame period at --fps {args.fps:g} ({1e3 / args.fps:g} ms)"
        value = e.value * factor if isinstance(e.value, int | float) else e.value
        raise ConfigError(option, value, allowed, unit) from None


def track_payload(tracked, config: dict) -> dict:
    """The JSON of a tracked video: provenance, then the frames and the rate."""
    from cogait.provenance import stamp

    frames = []
    for t, fix in zip(tracked.times_s, tracked.fixes, strict=True):
        if fix is None:
            frames.append({"t_s": t, "x_m": None, "z_m": None, "u_px": None, "v_px": None, "confidence": 0.0})
        else:
            frames.append({"t_s": t, "x_m": fix.x_m, "z_m": fix.z_m, "u_px": fix.u_px, "v_px": fix.v_px,
                           "confidence": fix.confidence})
    return {**stamp(config), "fps_processed": tracked.fps_processed, "frames_total": len(frames),
            "frames_lost": tracked.lost, "wall_s": tracked.wall_s, "frames": frames}


def run_track(args: argparse.Namespace) -> int:
    """Check every input and the output path before any work, then decode, track, report and write the JSON."""
    import cv2

    from cogait.estimation.heel_marker.tracker import TrackerSettings
    from cogait.estimation.heel_marker.video import camera_index, open_source, source_camera, track_capture

    camera = build_camera(args)
    settings = TrackerSettings(marker_radius_m=args.marker_radius_mm * 1e-3)
    check_output_paths(args.json)
    capture = open_source(args.video)
    try:
        container_fps = capture.get(cv2.CAP_PROP_FPS)
        camera = source_camera(capture, camera, args.fps)
        is_camera = camera_index(args.video) is not None
        max_frames = args.max_frames if args.max_frames is not None else (CAMERA_DEFAULT_FRAMES if is_camera else None)
        scale = args.decode_scale if args.decode_scale == "auto" else int(args.decode_scale)
        try:
            tracked = track_capture(capture, camera, settings, max_frames, scale=scale)
        except ConfigError as e:
            if e.field != "decode_scale":
                raise
            raise ConfigError("--decode-scale", args.decode_scale, e.allowed) from None
    finally:
        capture.release()
    camera = tracked.camera
    output = JsonOutput(args.json)
    if not tracked.fixes:
        raise ConfigError("VIDEO", args.video, "a video with at least one frame OpenCV can decode")
    config = {"video": str(args.video), "fov_deg": args.fov_deg, "distance_m": camera.distance_m,
              "fps_hz": camera.fps_hz,
              "fps_from": "container" if container_fps and 0.0 < container_fps < 10_000.0 else "--fps",
              "exposure_s": camera.exposure_s, "stamp": "mid-exposure: t_k = k / fps + exposure / 2",
              "width_px": camera.width_px, "height_px": camera.height_px, "metres_per_px": camera.metres_per_px,
              "axis_x_m": camera.axis_x_m, "axis_z_m": camera.axis_z_m, "marker_radius_m": settings.marker_radius_m,
              "gate_m": settings.gate_m, "gate_growth_m": settings.gate_growth_m,
              "max_speed_m_s": settings.max_speed_m_s, "max_gap_frames": settings.max_gap_frames,
              "max_frames": max_frames, "decode_scale": tracked.decode_scale}
    n = len(tracked.fixes)
    output.show(f"tracked {n} frames at {camera.width_px}x{camera.height_px} px, {camera.fps_hz:g} Hz "
                f"({camera.metres_per_px * 1e3:.2f} mm/px): {n - tracked.lost} fixes, {tracked.lost} lost; "
                f"{tracked.fps_processed:.0f} frames/s with decoding"
                f"{f' (at 1/{tracked.decode_scale} size)' if tracked.decode_scale > 1 else ''}")
    output.write(track_payload(tracked, config))
    return 0
