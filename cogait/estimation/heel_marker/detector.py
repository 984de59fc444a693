"""Finding the red circular heel marker in one colour frame, with a sub-pixel centre.

Steps, each chosen so that a changing light, noise and motion blur leave the answer alone:

1. **Redness** rho = R - max(G, B) (uint8, saturated at 0) for the mask. An offset added to all three channels
   cancels in the difference; a gain scales rho and R alike.
2. **Colour mask**: rho >= ``min_redness`` and rho >= ``min_chroma`` * R. The second test is gain-invariant and is
   the HSV test in disguise: red is the largest channel (hue near 0) and (R - max(G, B)) / R, a lower bound of HSV
   saturation, is high. Grey, blue, green and brownish textures fail it under any gain.
3. **Blobs** (outer contours, filled) of the mask, each grown by a few pixels (the blurred or anti-aliased rim is
   redder than the background but below the mask's threshold).
4. **Sub-pixel centre and shape** from the intensity-weighted moments of a *linear* redness,
   q = R - (G + B) / 2 (signed), less its local background level (the mean of q around the blob) and a noise
   floor, clipped at 0, over that grown component. A pixel's colour is linear in the fraction c of it the marker
   covers, and so is q (R - max(G, B) is not: it saturates at 0 on a background bluer than red, which would
   shave the rim off), so the weights are proportional to coverage: the centre is the coverage-weighted centroid,
   not the binary contour's. Motion blur averages the disc's coverage over the exposure: the weighted centroid of
   the blurred disc is the mean position over the exposure (= mid-exposure for a straight, evenly travelled
   segment), and the mass sum(w) stays that of the sharp disc.
5. **Gates** against the expected marker of radius r px (from the camera and the 20 mm of seed 002):
   - *area*: sum(w) / peak(w) (peak: the 3 x 3-smoothed maximum, which a blur shorter than the diameter leaves at
     full redness) is the disc's area pi r^2 under any blur; a bigger or smaller red thing, or a marker partly
     hidden, fails it.
   - *width*: the minor axis of the weighted covariance, sqrt(lambda_min), is r / 2 for a disc blurred along a
     line (blur only stretches the major axis); a bar, a hidden half, or a non-round blob fails it.
   - *blur length*: lambda_max - lambda_min = L^2 / 12 for a disc swept over L px; L longer than
     ``max_blur_radii`` * r means an elongated thing, not the marker.

A candidate that passes all gates carries a cost in [0, 1] (its worst area or width deviation over that gate's
tolerance);
the tracker combines it with the motion gate. ``detect`` looks in a region of interest when given one (the
tracker's window around its prediction), else the whole frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from cogait.errors import check_positive, check_range

_GROW_KERNEL = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
#: the smallest marker radius the detector takes [px]: below it the shape gates have too few pixels to measure
MIN_MARKER_RADIUS_PX = 2.0


@dataclass(frozen=True)
class DetectorSettings:
    """Colour thresholds (in 8-bit digital numbers, DN) and shape gates of the marker detector.

    marker_radius_px: expected marker radius in the image [px] (about 10 for 20 mm at 2 mm/px);
    min_redness: R - max(G, B) a marker pixel reaches at least [DN]; min_chroma: (R - max(G, B)) / R of a marker
    pixel at least [-]; weight_floor: linear redness above the local background subtracted before the moments,
    above the background's noise [DN]; area_tolerance, width_tolerance: allowed relative deviation of the area and
    of the minor axis from the disc's [-]; max_blur_radii: the longest blur accepted, in marker radii [-].
    """

    marker_radius_px: float = 10.0
    min_redness: float = 40.0
    min_chroma: float = 0.30
    weight_floor: float = 10.0
    area_tolerance: float = 0.12
    width_tolerance: float = 0.08
    max_blur_radii: float = 2.2

    def __post_init__(self):
        check_range("marker_radius_px", self.marker_radius_px, MIN_MARKER_RADIUS_PX, 500.0, "px")
        check_range("min_redness", self.min_redness, 1.0, 254.0, "DN")
        check_range("min_chroma", self.min_chroma, 0.0, 1.0)
        check_range("weight_floor", self.weight_floor, 0.0, self.min_redness, "DN")
        check_range("area_tolerance", self.area_tolerance, 0.0, 1.0, low_open=True)
        check_range("width_tolerance", self.width_tolerance, 0.0, 1.0, low_open=True)
        check_positive("max_blur_radii", self.max_blur_radii)

    @property
    def reach_px(self) -> float:
        """How far from its centre a blurred marker's pixels can lie [px]."""
        return self.marker_radius_px * (1.0 + 0.5 * self.max_blur_radii) + 3.0


@dataclass(frozen=True)
class Candidate:
    """A red blob that passed the marker's gates.

    u_px, v_px: sub-pixel centre in the full frame [px]; area_ratio: equivalent area / (pi r^2) [-];
    width_ratio: minor axis / (r / 2) [-]; blur_px: blur length along the major axis [px]; angle_rad: the major
    axis's direction in image coordinates [rad]; cost: worst gate deviation over its tolerance, in [0, 1] [-].
    """

    u_px: float
    v_px: float
    area_ratio: float
    width_ratio: float
    blur_px: float
    angle_rad: float
    cost: float


def redness(bgr: np.ndarray) -> np.ndarray:
    """R - max(G, B) of an 8-bit BGR image, saturated at 0 (uint8)."""
    b, g, r = cv2.split(bgr)
    return cv2.subtract(r, cv2.max(b, g))


def detect(frame_bgr: np.ndarray, settings: DetectorSettings,
           roi: tuple[int, int, int, int] | None = None) -> list[Candidate]:
    """The marker candidates in ``frame_bgr`` (uint8 BGR, H x W x 3), best (lowest cost) first.

    ``roi`` = (u0, v0, u1, v1), half-open pixel bounds, restricts the search (clipped to the frame)."""
    h, w = frame_bgr.shape[:2]
    if roi is None:
        u0, v0, u1, v1 = 0, 0, w, h
    else:
        u0, v0 = max(0, int(roi[0])), max(0, int(roi[1]))
        u1, v1 = min(w, int(roi[2])), min(h, int(roi[3]))
        if u1 - u0 < 3 or v1 - v0 < 3:
            return []
    # a view of the frame is strided; OpenCV's split copies a contiguous block several times faster
    image = np.ascontiguousarray(frame_bgr[v0:v1, u0:u1])
    b, g, r = cv2.split(image)
    rho = cv2.subtract(r, cv2.max(b, g))
    strong = cv2.compare(rho, settings.min_redness, cv2.CMP_GE)
    chroma = cv2.compare(rho, cv2.convertScaleAbs(r, alpha=settings.min_chroma), cv2.CMP_GE)
    mask = cv2.bitwise_and(strong, chroma)
    # outer contours rather than labelled components: as good for blobs (holes are filled, which a marker wants)
    # and several times cheaper than connectedComponentsWithStats on small windows
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    radius = settings.marker_radius_px
    disc_area = math.pi * radius * radius
    longest = 2.0 * radius * (1.0 + 0.5 * settings.max_blur_radii) + 4
    candidates = []
    linear = None  # computed only when a blob survives the cheap gates
    for contour in contours:
        x, y, bw, bh = cv2.boundingRect(contour)
        # cheap pre-gates before any moments: specks of noise, things far too small, big or long
        if min(bw, bh) < radius or max(bw, bh) > longest:
            continue
        area = cv2.contourArea(contour)
        if area < 0.25 * disc_area or area > 4.0 * disc_area:
            continue
        if linear is None:
            linear = cv2.subtract(r, cv2.addWeighted(g, 0.5, b, 0.5, 0.0), dtype=cv2.CV_16S)
        candidate = _measure(linear, mask, contour, (x, y, bw, bh), settings)
        if candidate is not None:
            u, v, *rest = candidate
            candidates.append(Candidate(u + u0, v + v0, *rest))
    candidates.sort(key=lambda c: c.cost)
    return candidates


def _measure(linear: np.ndarray, mask: np.ndarray, contour: np.ndarray, box: tuple[int, int, int, int],
             settings: DetectorSettings):
    """(u, v, area_ratio, width_ratio, blur_px, angle_rad, cost) of the blob inside ``contour``, in ``linear``'s
    coordinates (the signed redness R - (G + B) / 2), or None when it fails a gate."""
    x, y, bw, bh = box
    pad = 4
    h, w = linear.shape
    xa, ya, xb, yb = max(0, x - pad), max(0, y - pad), min(w, x + bw + pad), min(h, y + bh + pad)
    own = np.zeros((yb - ya, xb - xa), np.uint8)
    cv2.drawContours(own, [contour], -1, 1, thickness=cv2.FILLED, offset=(-xa, -ya))
    others = cv2.bitwise_and(mask[ya:yb, xa:xb], cv2.compare(own, 0, cv2.CMP_EQ))
    grown = cv2.dilate(own, _GROW_KERNEL)
    q = linear[ya:yb, xa:xb].astype(np.float32)
    outside = cv2.bitwise_and(cv2.compare(grown, 0, cv2.CMP_EQ), cv2.compare(others, 0, cv2.CMP_EQ))
    if not cv2.countNonZero(outside):
        return None
    # the background's own redness is smooth (light and texture change all channels alike), so its mean around the
    # blob is its level under the blob
    background = cv2.mean(q, mask=outside)[0]
    # a neighbouring red blob must not lend its rim to this one's moments
    grown[others != 0] = 0
    weights = q - np.float32(background + settings.weight_floor)
    np.maximum(weights, 0.0, out=weights)
    weights *= grown
    m = cv2.moments(weights)
    mass = m["m00"]
    if mass <= 0.0:
        return None
    peak = cv2.minMaxLoc(cv2.blur(weights, (3, 3)), mask=own)[1]
    if peak <= 0.0:
        return None
    radius = settings.marker_radius_px
    # undo the floor's clip: what it took from every pixel it kept, so a blurred disc's wider, fainter support
    # does not read as a smaller area
    floor = settings.weight_floor
    area_ratio = (mass + floor * cv2.countNonZero(weights)) / (peak + floor) / (math.pi * radius * radius)
    cxx, czz, cxz = m["mu20"] / mass, m["mu02"] / mass, m["mu11"] / mass
    half_trace = 0.5 * (cxx + czz)
    spread = math.sqrt(max(0.25 * (cxx - czz) ** 2 + cxz * cxz, 0.0))
    lam_max, lam_min = half_trace + spread, max(half_trace - spread, 0.0)
    width_ratio = math.sqrt(lam_min) / (0.5 * radius)
    blur_px = math.sqrt(12.0 * max(lam_max - lam_min, 0.0))
    area_dev = abs(area_ratio - 1.0) / settings.area_tolerance
    width_dev = abs(width_ratio - 1.0) / settings.width_tolerance
    cost = max(area_dev, width_dev)
    # a long blur is no defect of a marker (the cost ignores it), but beyond the limit the blob is a bar
    if cost > 1.0 or blur_px > settings.max_blur_radii * radius:
        return None
    angle = 0.5 * math.atan2(2.0 * cxz, cxx - czz)
    u = xa + m["m10"] / mass
    v = ya + m["m01"] / mass
    return u, v, area_ratio, width_ratio, blur_px, angle, cost
