"""The walk's feedback law as the compiled step takes it (plant.law_torque): eq. (18)'s H-infinity gain, or a
computed-torque PD, packed, with the H-infinity synthesis computed once per design and kept on disk.

The synthesis takes seconds (``cogait exoskeleton synthesize``); a walk only needs its result: the scheduling's
directions and box and X(rho)'s basis. They are cached under ``$COGAIT_CACHE`` (default ``~/.cache/cogait``) in a
file named by a hash of the design and of the body, so a changed design or body solves again; a cache that cannot
be written is skipped, not an error.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cogait.devices.exoskeleton.body import Biped
from cogait.devices.exoskeleton.channels import HINF, LAW, LAWS
from cogait.devices.exoskeleton.tracking_lpv import TrackingDesign, synthesize_tracking
from cogait.errors import ConfigError

#: the cache file's format; bump it when the packed arrays change or the synthesis does (2: X's floor at the
#: corners only, which solves to the same gamma by another path; 3: Clarabel at 1e-6 with faer's LDL)
CACHE_FORMAT = 3


@dataclass(frozen=True)
class FeedbackLaw:
    """The packed law (LAW) and its arrays: the scheduling's mean of vec N (36,), directions (m, 36), centre and
    half-range (m,), X(rho)'s basis (k, 12, 12), B2 (12, 6), C2 (6, 12); and gamma (NaN for the PD)."""

    law: np.ndarray
    mean: np.ndarray
    directions: np.ndarray
    centre: np.ndarray
    half: np.ndarray
    xs: np.ndarray
    b2: np.ndarray
    c2: np.ndarray
    gamma: float

    def arrays(self) -> tuple:
        """The kernel's arguments, in its order."""
        return self.law, self.mean, self.directions, self.centre, self.half, self.xs, self.b2, self.c2


def computed_torque(design: TrackingDesign) -> FeedbackLaw:
    """The PD at the design's bandwidth (no synthesis)."""
    law = LAW.pack(law=float(LAWS.index("computed_torque")), bandwidth=design.bandwidth_rad_s, parameters=0.0,
                   basis_size=1.0)
    return FeedbackLaw(law, np.zeros(36), np.zeros((1, 36)), np.zeros(1), np.ones(1), np.eye(12)[None],
                       np.zeros((12, 6)), np.zeros((6, 12)), float("nan"))


def _key(design: TrackingDesign, biped: Biped) -> str:
    return hashlib.sha256(repr((CACHE_FORMAT, design, biped)).encode()).hexdigest()[:20]


def cache_dir() -> Path:
    return Path(os.environ.get("COGAIT_CACHE", Path.home() / ".cache" / "cogait"))


def hinf(design: TrackingDesign, biped: Biped, use_cache: bool = True) -> FeedbackLaw:
    """Eq. (18)'s law of ``design`` for ``biped``: loaded from the cache, or synthesised (and cached)."""
    path = cache_dir() / f"exoskeleton-hinf-{_key(design, biped)}.npz"
    if use_cache and path.exists():
        try:
            with np.load(path) as f:
                return FeedbackLaw(*(f[k] for k in ("law", "mean", "directions", "centre", "half", "xs", "b2",
                                                    "c2")), float(f["gamma"]))
        except (OSError, KeyError, ValueError):
            pass  # a damaged cache is solved again
    controller = synthesize_tracking(biped, design)
    if not controller.synthesis.feasible:
        raise ConfigError("design", design, "a design whose LMIs are feasible (cogait exoskeleton synthesize)")
    s, plant, syn = controller.sched, controller.plant, controller.synthesis
    law = LAW.pack(law=float(HINF), bandwidth=design.bandwidth_rad_s, parameters=float(len(s.centre)),
                   basis_size=float(len(syn.x)))
    out = FeedbackLaw(law, s.mean, s.directions, s.centre, s.half_range, np.ascontiguousarray(syn.x),
                      np.ascontiguousarray(plant.b2), np.ascontiguousarray(plant.c2), float(syn.gamma))
    if use_cache:
        _store(path, out)
    return out


def _store(path: Path, law: FeedbackLaw) -> None:
    """Write the cache atomically (a temporary file renamed), or not at all."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".npz", delete=False) as tmp:
            np.savez(tmp, law=law.law, mean=law.mean, directions=law.directions, centre=law.centre, half=law.half,
                     xs=law.xs, b2=law.b2, c2=law.c2, gamma=law.gamma)
        os.replace(tmp.name, path)
    except OSError:
        pass


def feedback_law(name: str, design: TrackingDesign, biped: Biped) -> FeedbackLaw:
    """The law called ``name`` (channels.LAWS)."""
    if name not in LAWS:
        raise ConfigError("controller", name, f"one of {', '.join(LAWS)}")
    return hinf(design, biped) if name == "hinf" else computed_torque(design)
