"""The heel camera as a pinhole looking at the sagittal (marker) plane from the side.

The MIT-Skywalker seed (002, camera paragraph near Fig. 5) places a webcam at each side of the device,
about 1.10 m from the heel marker, with a view angle of about 60 degrees, delivering colour images at 30 Hz.
The image size is not printed; 640 x 480 is this model's default (SEED-NOTES 002 "The camera": 60 degrees at
1.10 m covers 2 * 1.10 * tan(30 deg) = 1.27 m, about 2 mm per pixel).

Conventions (one place, used by the detector, the tracker, the renderer and the CLI):

- The camera looks at the leg's side with the walking direction to the image's right: world x (forward) grows
  with the column u, world z (up) grows *against* the row v (rows grow downward).
- Pixel (row i, column j) has its centre at (u, v) = (j, i); the image spans u in [-0.5, W - 0.5]. The principal
  point defaults to the image centre ((W - 1)/2, (H - 1)/2).
- The horizontal field of view spans the full image width: focal length f = (W / 2) / tan(fov / 2) pixels.
  Pixels are square, so one pixel at the marker plane is distance / f metres in x and in z.
- The optical axis pierces the marker plane at world (axis_x_m, axis_z_m): the principal point sees that point.
- A frame is stamped at mid-exposure: frame k of a stream starting at t0 is exposed over
  [t0 + k / fps, t0 + k / fps + exposure] and stamped t0 + k / fps + exposure / 2. A moving marker is blurred over
  the exposure, and the centre of its blur is (for a path without much curvature inside 10 ms) where it was at
  mid-exposure, so that is the time its measured position belongs to.

The model has no lens distortion: a webcam's radial distortion would be calibrated away before this model (not
done here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from cogait.errors import ConfigError, check_finite, check_integer, check_positive, check_range

#: seed 002: "angle of view of the camera (approx. 60 deg)"
SEED_FOV_RAD = math.radians(60.0)
#: seed 002: "a camera positioning distance from the tracked marker of 110 cm"
SEED_DISTANCE_M = 1.10
#: seed 002: "colored images at the frequency of 30 Hz"
SEED_FPS_HZ = 30.0
#: seed 002: the marker is "a circle with an approximate radius of 20mm"
SEED_MARKER_RADIUS_M = 0.020
#: not in the seed: a typical webcam exposure indoors (SEED-NOTES 002: 6-14 px of blur at gait speeds)
DEFAULT_EXPOSURE_S = 0.010


@dataclass(frozen=True)
class PinholeCamera:
    """A side-on pinhole camera at ``distance_m`` from the marker plane (see the module's conventions).

    width_px, height_px: image size [px]; fov_rad: horizontal field of view [rad], in (0, pi);
    distance_m: optical centre to marker plane [m]; fps_hz: frame rate [Hz]; exposure_s: exposure time [s], at most
    one frame period; principal_u_px / principal_v_px: principal point [px] (None: the image centre);
    axis_x_m / axis_z_m: world point on the optical axis in the marker plane [m].
    """

    width_px: int = 640
    height_px: int = 480
    fov_rad: float = SEED_FOV_RAD
    distance_m: float = SEED_DISTANCE_M
    fps_hz: float = SEED_FPS_HZ
    exposure_s: float = DEFAULT_EXPOSURE_S
    principal_u_px: float | None = None
    principal_v_px: float | None = None
    axis_x_m: float = 0.0
    axis_z_m: float = 0.0

    def __post_init__(self):
        check_integer("width_px", self.width_px, 16, 100_000, "px")
        check_integer("height_px", self.height_px, 16, 100_000, "px")
        fov = check_finite("fov_rad", self.fov_rad, "rad")
        if not 0.0 < fov < math.pi:
            raise ConfigError("fov_rad", self.fov_rad, "(0, pi) (0 to 180 deg, both open)", "rad")
        check_positive("distance_m", self.distance_m, "m")
        check_positive("fps_hz", self.fps_hz, "Hz")
        check_range("exposure_s", self.exposure_s, 0.0, 1.0 / float(self.fps_hz), "s")
        for name in ("principal_u_px", "principal_v_px"):
            value = getattr(self, name)
            if value is not None:
                check_finite(name, value, "px")
        check_finite("axis_x_m", self.axis_x_m, "m")
        check_finite("axis_z_m", self.axis_z_m, "m")

    @property
    def focal_px(self) -> float:
        """Focal length [px]: (W / 2) / tan(fov / 2)."""
        return 0.5 * self.width_px / math.tan(0.5 * self.fov_rad)

    @property
    def metres_per_px(self) -> float:
        """Size of one pixel at the marker plane [m/px]."""
        return self.distance_m / self.focal_px

    @property
    def principal_point_px(self) -> tuple[float, float]:
        """(u, v) of the principal point [px]."""
        u = 0.5 * (self.width_px - 1) if self.principal_u_px is None else float(self.principal_u_px)
        v = 0.5 * (self.height_px - 1) if self.principal_v_px is None else float(self.principal_v_px)
        return u, v

    @property
    def view_width_m(self) -> float:
        """Width of the marker plane the image covers [m]: 2 d tan(fov / 2)."""
        return self.width_px * self.metres_per_px

    def world_to_pixel(self, x_m, z_m):
        """(u, v) [px] of world points (x, z) [m] in the marker plane (scalars or arrays)."""
        cu, cv = self.principal_point_px
        scale = self.focal_px / self.distance_m
        u = cu + (np.asarray(x_m, dtype=np.float64) - self.axis_x_m) * scale
        v = cv - (np.asarray(z_m, dtype=np.float64) - self.axis_z_m) * scale
        return u, v

    def pixel_to_world(self, u_px, v_px):
        """(x, z) [m] in the marker plane of pixel positions (u, v) [px] (scalars or arrays)."""
        cu, cv = self.principal_point_px
        scale = self.distance_m / self.focal_px
        x = self.axis_x_m + (np.asarray(u_px, dtype=np.float64) - cu) * scale
        z = self.axis_z_m - (np.asarray(v_px, dtype=np.float64) - cv) * scale
        return x, z

    def decoded_at(self, scale: int) -> PinholeCamera:
        """This camera as its images decoded at 1/``scale`` of their size (a JPEG's DCT scaling): each decoded pixel
        the mean of a ``scale`` x ``scale`` block, so decoded pixel (u, v) is the source's ``scale`` (u, v) +
        (``scale`` - 1) / 2, and the image ceil(W / scale) x ceil(H / scale)."""
        check_integer("scale", scale, 1, 8)
        if scale == 1:
            return self
        width, height = -(-self.width_px // scale), -(-self.height_px // scale)
        focal = self.focal_px / scale
        cu, cv = self.principal_point_px
        shift = 0.5 * (scale - 1)
        return replace(self, width_px=width, height_px=height, fov_rad=2.0 * math.atan(0.5 * width / focal),
                       principal_u_px=(cu - shift) / scale, principal_v_px=(cv - shift) / scale)

    def length_px(self, length_m: float) -> float:
        """A length in the marker plane [m] in pixels."""
        return float(length_m) / self.metres_per_px

    def frame_time_s(self, k, t0_s: float = 0.0):
        """Mid-exposure stamp [s] of frame index ``k`` (int or array): t0 + k / fps + exposure / 2."""
        return t0_s + np.asarray(k, dtype=np.float64) / self.fps_hz + 0.5 * self.exposure_s

    def exposure_start_s(self, k, t0_s: float = 0.0):
        """Start of frame ``k``'s exposure [s]: t0 + k / fps."""
        return t0_s + np.asarray(k, dtype=np.float64) / self.fps_hz
