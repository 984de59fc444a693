"""Synthetic heel-camera frames with known ground truth, through the same pinhole model the tracker uses.

A frame is drawn in albedo (reflectance, 8-bit digital numbers, DN) and then lit and exposed:

1. a textured, slightly tinted background (seeded random texture at two scales; no red in it);
2. distractors painted on the background: red discs and red bars, each at fixed pixels, each visible in a range of
   frames (a red thing of the wrong size or shape, or of the right size far from the heel's track);
3. the marker: a disc of ``marker_radius_m`` through the camera, anti-aliased by supersampling (``supersample``^2
   samples per pixel, each with a one-sample soft edge) and motion-blurred by averaging its coverage over the
   exposure [t0 + k / fps, t0 + k / fps + exposure] (time samples no more than half a pixel of travel apart);
4. occluders in front of the marker: grey bars at fixed pixels over a range of frames;
5. lighting: a gain and an offset that drift in time (sinusoids of different periods) and a fixed left-to-right
   illumination gradient; then Gaussian sensor noise, rounding and clipping to uint8.

The truth of frame k is the path at its mid-exposure stamp (:meth:`PinholeCamera.frame_time_s`). Frames are BGR
(OpenCV's order). All randomness comes from one seeded numpy Generator: the same scene and seed give the same frames.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from cogait.errors import check_integer, check_nonnegative, check_positive, check_range
from cogait.estimation.heel_marker.camera import SEED_MARKER_RADIUS_M, PinholeCamera

#: a red marker's albedo, BGR [DN] (saturated red, as a printed or painted sticker)
MARKER_BGR = (40.0, 35.0, 180.0)


@dataclass(frozen=True)
class RedDisc:
    """A red disc painted on the background: centre (u_px, v_px) [px], radius_px [px], visible in frames
    first <= k < last (last None: to the end)."""

    u_px: float
    v_px: float
    radius_px: float
    first: int = 0
    last: int | None = None
    bgr: tuple[float, float, float] = MARKER_BGR


@dataclass(frozen=True)
class RedBar:
    """A red bar painted on the background: centre (u_px, v_px) [px], length_px x width_px [px], turned by
    angle_rad from the image's u axis, visible in frames first <= k < last."""

    u_px: float
    v_px: float
    length_px: float
    width_px: float
    angle_rad: float = 0.0
    first: int = 0
    last: int | None = None
    bgr: tuple[float, float, float] = MARKER_BGR


@dataclass(frozen=True)
class Occluder:
    """A grey bar in front of the marker, covering u0 <= u < u1, v0 <= v < v1 [px], in frames first <= k < last."""

    u0_px: float
    v0_px: float
    u1_px: float
    v1_px: float
    first: int = 0
    last: int | None = None
    bgr: tuple[float, float, float] = (95.0, 100.0, 100.0)


@dataclass(frozen=True)
class Scene:
    """What the renderer draws besides the marker's path (see the module docstring).

    marker_radius_m: the marker's radius [m] (seed 002: about 20 mm); noise_dn: sensor noise, standard deviation
    [DN]; gain_drift: relative amplitude of the lighting gain's drift [-]; offset_drift_dn: amplitude of the
    lighting offset's drift [DN]; drift_period_s: period of the gain's drift [s] (the offset's is 1.7 times
    longer); gradient: relative left-to-right illumination change across the frame [-]; texture_dn: amplitude of
    the background's texture [DN]; supersample: samples per pixel along each axis; seed: the random seed.
    """

    marker_radius_m: float = SEED_MARKER_RADIUS_M
    marker_bgr: tuple[float, float, float] = MARKER_BGR
    noise_dn: float = 2.0
    gain_drift: float = 0.20
    offset_drift_dn: float = 20.0
    drift_period_s: float = 3.0
    gradient: float = 0.15
    texture_dn: float = 30.0
    distractors: tuple = ()
    occluders: tuple = ()
    supersample: int = 4
    seed: int = 0

    def __post_init__(self):
        check_positive("marker_radius_m", self.marker_radius_m, "m")
        check_nonnegative("noise_dn", self.noise_dn, "DN")
        check_range("gain_drift", self.gain_drift, 0.0, 0.9)
        check_nonnegative("offset_drift_dn", self.offset_drift_dn, "DN")
        check_positive("drift_period_s", self.drift_period_s, "s")
        check_range("gradient", self.gradient, 0.0, 0.9)
        check_nonnegative("texture_dn", self.texture_dn, "DN")
        check_integer("supersample", self.supersample, 1, 16)
        check_integer("seed", self.seed, 0, 2**63 - 1)


def _visible(item, k: int) -> bool:
    return item.first <= k and (item.last is None or k < item.last)


def _sample_axes(x0: int, x1: int, y0: int, y1: int, s: int) -> tuple[np.ndarray, np.ndarray]:
    """Sub-sample coordinates (u along columns, v along rows) of pixels [x0, x1) x [y0, y1), s per pixel."""
    offsets = (np.arange(s) + 0.5) / s - 0.5
    su = (np.arange(x0, x1)[:, None] + offsets[None, :]).ravel()
    sv = (np.arange(y0, y1)[:, None] + offsets[None, :]).ravel()
    return su, sv


def _pool(samples: np.ndarray, s: int) -> np.ndarray:
    h, w = samples.shape[0] // s, samples.shape[1] // s
    return samples.reshape(h, s, w, s).mean(axis=(1, 3))


def disc_coverage(u_px: np.ndarray, v_px: np.ndarray, radius_px: float, box: tuple[int, int, int, int],
                  supersample: int) -> np.ndarray:
    """Fraction of each pixel of ``box`` = (x0, y0, x1, y1) a disc covers, averaged over its centre positions
    (u_px[j], v_px[j]) (equal time steps of an exposure)."""
    x0, y0, x1, y1 = box
    s = supersample
    su, sv = _sample_axes(x0, x1, y0, y1, s)
    acc = np.zeros((sv.size, su.size))
    for uc, vc in zip(np.atleast_1d(u_px), np.atleast_1d(v_px), strict=True):
        d = np.sqrt((sv[:, None] - vc) ** 2 + (su[None, :] - uc) ** 2)
        acc += np.clip((radius_px - d) * s + 0.5, 0.0, 1.0)
    return _pool(acc / max(np.atleast_1d(u_px).size, 1), s)


def bar_coverage(bar: RedBar, box: tuple[int, int, int, int], supersample: int) -> np.ndarray:
    """Fraction of each pixel of ``box`` a (turned) bar covers."""
    x0, y0, x1, y1 = box
    s = supersample
    su, sv = _sample_axes(x0, x1, y0, y1, s)
    du, dv = su[None, :] - bar.u_px, sv[:, None] - bar.v_px
    c, sn = math.cos(bar.angle_rad), math.sin(bar.angle_rad)
    along, across = du * c + dv * sn, -du * sn + dv * c
    inside_a = np.clip((0.5 * bar.length_px - np.abs(along)) * s + 0.5, 0.0, 1.0)
    inside_b = np.clip((0.5 * bar.width_px - np.abs(across)) * s + 0.5, 0.0, 1.0)
    return _pool(inside_a * inside_b, s)


def _box_around(u_lo: float, u_hi: float, v_lo: float, v_hi: float, margin: float, w: int, h: int):
    x0, y0 = max(0, int(math.floor(u_lo - margin))), max(0, int(math.floor(v_lo - margin)))
    x1, y1 = min(w, int(math.ceil(u_hi + margin)) + 1), min(h, int(math.ceil(v_hi + margin)) + 1)
    return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None


def _composite(albedo: np.ndarray, coverage: np.ndarray, box, bgr) -> None:
    x0, y0, x1, y1 = box
    patch = albedo[y0:y1, x0:x1]
    c = coverage[:, :, None]
    patch *= 1.0 - c
    patch += c * np.asarray(bgr, dtype=np.float64)[None, None, :]


class SyntheticVideo:
    """Frames of a marker moving along ``path`` (t [s] -> (x, z) [m], vectorised) seen by ``camera`` in ``scene``."""

    def __init__(self, camera: PinholeCamera, path: Callable, scene: Scene = Scene()):
        self.camera = camera
        self.path = path
        self.scene = scene
        self.marker_radius_px = camera.length_px(scene.marker_radius_m)
        rng = np.random.default_rng(scene.seed)
        self._noise_rng = rng
        self._background = self._make_background(rng)
        w = camera.width_px
        self._field = (1.0 + scene.gradient * (np.arange(w) / max(w - 1, 1) - 0.5))[None, :, None]

    def _make_background(self, rng: np.random.Generator) -> np.ndarray:
        cam, scene = self.camera, self.scene
        h, w = cam.height_px, cam.width_px

        def smooth_noise(cell: int, channels: int) -> np.ndarray:
            coarse = rng.standard_normal((max(2, h // cell), max(2, w // cell), channels)).astype(np.float32)
            big = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
            return big.reshape(h, w, channels)

        luminance = 0.6 * smooth_noise(32, 1) + 0.4 * smooth_noise(4, 1)
        tint = smooth_noise(64, 3) * 6.0
        # a cool (blue-green) cast: the background's redness R - max(G, B) stays negative
        base = np.array([118.0, 112.0, 96.0])
        albedo = base[None, None, :] + scene.texture_dn * luminance + tint
        return np.clip(albedo, 0.0, 255.0).astype(np.float64)

    def truth_m(self, k):
        """World (x, z) [m] of the marker at frame ``k``'s mid-exposure stamp."""
        return self.path(self.camera.frame_time_s(k))

    def truth_px(self, k):
        """Image (u, v) [px] of the marker at frame ``k``'s mid-exposure stamp."""
        return self.camera.world_to_pixel(*self.truth_m(k))

    def frame(self, k: int) -> np.ndarray:
        """Frame ``k`` as uint8 BGR (H x W x 3). Frames are independent; call them in order for the noise to follow
        the seed as a sequence."""
        cam, scene = self.camera, self.scene
        h, w = cam.height_px, cam.width_px
        s = scene.supersample
        albedo = self._background.copy()
        for item in scene.distractors:
            if not _visible(item, k):
                continue
            if isinstance(item, RedDisc):
                box = _box_around(item.u_px, item.u_px, item.v_px, item.v_px, item.radius_px + 2, w, h)
                if box is not None:
                    cover = disc_coverage(np.array([item.u_px]), np.array([item.v_px]), item.radius_px, box, s)
                    _composite(albedo, cover, box, item.bgr)
            else:
                reach = 0.5 * math.hypot(item.length_px, item.width_px) + 2
                box = _box_around(item.u_px, item.u_px, item.v_px, item.v_px, reach, w, h)
                if box is not None:
                    _composite(albedo, bar_coverage(item, box, s), box, item.bgr)
        start = float(cam.exposure_start_s(k))
        ends_u, ends_v = cam.world_to_pixel(*self.path(np.array([start, start + cam.exposure_s])))
        travel = float(math.hypot(ends_u[1] - ends_u[0], ends_v[1] - ends_v[0]))
        samples = 1 if cam.exposure_s == 0.0 else max(4, int(math.ceil(2.0 * travel)) + 1)
        times = start + cam.exposure_s * (np.arange(samples) + 0.5) / samples
        mu, mv = cam.world_to_pixel(*self.path(times))
        r = self.marker_radius_px
        box = _box_around(float(mu.min()), float(mu.max()), float(mv.min()), float(mv.max()), r + 2, w, h)
        if box is not None:
            _composite(albedo, disc_coverage(mu, mv, r, box, s), box, scene.marker_bgr)
        for item in scene.occluders:
            if _visible(item, k):
                x0, y0 = max(0, int(round(item.u0_px))), max(0, int(round(item.v0_px)))
                x1, y1 = min(w, int(round(item.u1_px))), min(h, int(round(item.v1_px)))
                if x1 > x0 and y1 > y0:
                    albedo[y0:y1, x0:x1] = np.asarray(item.bgr, dtype=np.float64)
        t = float(cam.frame_time_s(k))
        phase = 2.0 * math.pi * t / scene.drift_period_s
        gain = 1.0 + scene.gain_drift * math.sin(phase)
        offset = scene.offset_drift_dn * math.sin(phase / 1.7 + 1.0)
        image = albedo * (gain * self._field) + offset
        if scene.noise_dn > 0.0:
            image += self._noise_rng.standard_normal(image.shape) * scene.noise_dn
        return np.clip(np.rint(image), 0.0, 255.0).astype(np.uint8)

    def frames(self, n: int):
        """The first ``n`` frames, in order (a generator)."""
        for k in range(n):
            yield self.frame(k)
