"""Following the heel marker over frames: a constant-velocity motion gate, "lost" rather than a wrong position.

Per frame the tracker is in one of three states:

- **tracking** (the previous frame gave a fix, the velocity is known from the last two fixes): the marker is looked
  for only in a window around the constant-velocity prediction, and a candidate farther than ``gate_m`` from the
  prediction is refused. The gate covers what constant velocity misses in one frame: |a| / fps^2 is 33 mm at
  30 m/s^2 and 30 Hz; 80 mm leaves room for heel strike.
- **coasting** (no fix for n <= ``max_gap_frames`` frames, or a single fix without a velocity): the gate grows by
  ``gate_growth_m`` per frame missed, and by ``max_speed_m_s`` / fps when the velocity is unknown, around the
  coasting prediction; the nearest candidate inside it is taken.
- **searching** (never acquired, or lost for longer than ``max_gap_frames``): the whole frame is searched and every
  candidate starts or extends a *tentative* track (the same motion gate, frame to frame). A tentative track becomes
  the track once it has been seen in ``confirm_frames`` consecutive frames and has moved at least
  ``min_travel_m`` over them: on a treadmill the heel never stands still for long, while a red disc of the
  marker's size painted on the device does. Two tentative tracks confirmed in the same frame are "lost", not a
  guess. The frames spent confirming are reported lost (an online tracker cannot go back).

Among several candidates inside a gate, the one with the lowest combined cost, max(shape cost, distance / gate),
wins. A frame without an accepted candidate returns None (lost). The fix's ``confidence`` is 1 - that cost:
1 for a perfect disc on the prediction, 0 at a gate's edge.

Searching only a window once tracking is what makes the per-frame cost small: about (2 (gate + marker reach))^2
pixels instead of the whole frame; the full frame is read only while searching.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cogait.errors import check_integer, check_nonnegative, check_positive
from cogait.estimation.heel_marker.camera import SEED_MARKER_RADIUS_M, PinholeCamera
from cogait.estimation.heel_marker.detector import DetectorSettings, detect


@dataclass(frozen=True)
class TrackerSettings:
    """The motion gate, in the marker plane.

    marker_radius_m: the marker's radius [m]; gate_m: the gate's radius around a constant-velocity prediction [m];
    gate_growth_m: how much the gate grows per frame without a fix [m]; max_speed_m_s: the fastest heel speed the
    gate allows for when the velocity is unknown [m/s]; max_gap_frames: frames without a fix after which the track
    is dropped and the whole frame searched [frames]; confirm_frames: consecutive frames a new track must be seen in
    [frames]; min_travel_m: how far it must move over them [m].
    """

    marker_radius_m: float = SEED_MARKER_RADIUS_M
    gate_m: float = 0.08
    gate_growth_m: float = 0.02
    max_speed_m_s: float = 4.0
    max_gap_frames: int = 5
    confirm_frames: int = 3
    min_travel_m: float = 0.015

    def __post_init__(self):
        check_positive("marker_radius_m", self.marker_radius_m, "m")
        check_positive("gate_m", self.gate_m, "m")
        check_positive("gate_growth_m", self.gate_growth_m, "m")
        check_positive("max_speed_m_s", self.max_speed_m_s, "m/s")
        check_integer("max_gap_frames", self.max_gap_frames, 0, 10_000, "frames")
        check_integer("confirm_frames", self.confirm_frames, 2, 100, "frames")
        check_nonnegative("min_travel_m", self.min_travel_m, "m")


@dataclass(frozen=True)
class Fix:
    """The marker found in frame ``frame``: (u_px, v_px) [px] in the image, (x_m, z_m) [m] in the world, t_s its
    mid-exposure stamp [s], confidence in [0, 1] [-]."""

    frame: int
    t_s: float
    u_px: float
    v_px: float
    x_m: float
    z_m: float
    confidence: float


@dataclass
class HeelMarkerTracker:
    """Tracks the marker through consecutive frames of ``camera`` (call :meth:`update` once per frame, in order)."""

    camera: PinholeCamera
    settings: TrackerSettings = field(default_factory=TrackerSettings)
    detector: DetectorSettings | None = None
    t0_s: float = 0.0

    def __post_init__(self):
        radius_px = self.camera.length_px(self.settings.marker_radius_m)
        if self.detector is None:
            self.detector = DetectorSettings(marker_radius_px=radius_px)
        self._frame = 0
        self._last: np.ndarray | None = None  # (u, v) of the last fix [px]
        self._velocity: np.ndarray | None = None  # [px/frame]
        self._gap = 0  # frames since the last fix
        self._tentative: list[list[np.ndarray]] = []  # while searching: recent positions of each candidate track

    @property
    def state(self) -> str:
        """"tracking", "coasting" or "searching" for the next frame."""
        if self._last is None or self._gap > self.settings.max_gap_frames:
            return "searching"
        return "tracking" if self._gap == 0 and self._velocity is not None else "coasting"

    def _gate(self) -> tuple[np.ndarray, float] | None:
        """(prediction [px], gate radius [px]) for the next frame, or None when searching."""
        if self.state == "searching":
            return None
        cam, s = self.camera, self.settings
        n = self._gap + 1  # frames from the last fix to the one being processed
        radius = cam.length_px(s.gate_m + s.gate_growth_m * (n - 1))
        if self._velocity is None:
            prediction = self._last
            radius += cam.length_px(s.max_speed_m_s / cam.fps_hz) * n
        else:
            prediction = self._last + self._velocity * n
        return prediction, radius

    def miss(self) -> None:
        """A frame that could not be read (a corrupt packet): counted as one without a fix."""
        self._frame += 1
        self._no_fix()

    def _no_fix(self) -> None:
        self._gap += 1
        if self._gap > self.settings.max_gap_frames:
            self._velocity = None

    def update(self, frame_bgr: np.ndarray) -> Fix | None:
        """The marker's fix in the next frame, or None when it is lost there."""
        k = self._frame
        self._frame += 1
        gate = self._gate()
        velocity = None
        if gate is None:
            chosen, velocity = self._search(frame_bgr)
        else:
            prediction, radius = gate
            reach = radius + self.detector.reach_px
            roi = (int(prediction[0] - reach), int(prediction[1] - reach),
                   int(math.ceil(prediction[0] + reach)) + 1, int(math.ceil(prediction[1] + reach)) + 1)
            chosen = None
            for c in detect(frame_bgr, self.detector, roi):
                distance = math.hypot(c.u_px - prediction[0], c.v_px - prediction[1])
                if distance > radius:
                    continue
                cost = max(c.cost, distance / radius)
                if chosen is None or cost < chosen[1]:
                    chosen = (c, cost)
        if chosen is None:
            self._no_fix()
            return None
        candidate, cost = chosen
        position = np.array([candidate.u_px, candidate.v_px])
        n = self._gap + 1
        if gate is None:
            self._velocity = velocity
            self._tentative = []
        # a velocity from fixes more than a few frames apart says little about the next frame
        elif n <= 3:
            self._velocity = (position - self._last) / n
        else:
            self._velocity = None
        self._last = position
        self._gap = 0
        x, z = self.camera.pixel_to_world(candidate.u_px, candidate.v_px)
        return Fix(frame=k, t_s=float(self.camera.frame_time_s(k, self.t0_s)), u_px=candidate.u_px,
                   v_px=candidate.v_px, x_m=float(x), z_m=float(z), confidence=max(0.0, 1.0 - cost))

    def _search(self, frame_bgr: np.ndarray):
        """((candidate, cost), velocity [px/frame]) of the one tentative track confirmed in this frame, or
        (None, None)."""
        cam, s = self.camera, self.settings
        found = detect(frame_bgr, self.detector)
        positions = [np.array([c.u_px, c.v_px]) for c in found]
        used = set()
        chains = []
        for chain in self._tentative:
            if len(chain) >= 2:
                prediction, radius = 2.0 * chain[-1] - chain[-2], cam.length_px(s.gate_m)
            else:
                prediction, radius = chain[-1], cam.length_px(s.gate_m + s.max_speed_m_s / cam.fps_hz)
            best = None
            for i, p in enumerate(positions):
                d = float(np.hypot(*(p - prediction)))
                if d <= radius and (best is None or d < best[1]):
                    best = (i, d)
            if best is not None:
                used.add(best[0])
                chains.append([*chain[-(s.confirm_frames - 1):], positions[best[0]]])
        chains += [[p] for i, p in enumerate(positions) if i not in used]
        self._tentative = chains
        travel = cam.length_px(s.min_travel_m)
        confirmed = [i for i, chain in enumerate(chains)
                     if len(chain) >= s.confirm_frames and float(np.hypot(*(chain[-1] - chain[0]))) >= travel]
        if len(confirmed) != 1:
            return None, None
        chain = chains[confirmed[0]]
        index = next(i for i, p in enumerate(positions) if p is chain[-1])
        return (found[index], found[index].cost), chain[-1] - chain[-2]
