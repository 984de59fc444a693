"""How close a reference is to what the patient wants (the Table I error columns)."""

from __future__ import annotations

import numpy as np

from cogait.gait.nominal import NominalGait
from cogait.gait.parameterisation import TrajectoryParams


def rms_difference(p: TrajectoryParams, q: TrajectoryParams, gait: NominalGait,
                   samples: int = 1000) -> np.ndarray:
    """RMS of eq.-(5) trajectory p minus q over one nominal stride from heel strike, per joint [rad]."""
    t = np.arange(samples) * (gait.stride_period_s / samples)
    diff = p.angles(gait, t) - q.angles(gait, t)
    return np.sqrt(np.mean(diff**2, axis=0))


def relative_error_change(initial: TrajectoryParams, adapted: TrajectoryParams,
                          desired: TrajectoryParams, gait: NominalGait) -> np.ndarray:
    """(RMS(adapted - desired) - RMS(initial - desired)) / RMS(initial - desired), per joint.

    -1 is a perfect adaptation, 0 none, positive a move away from the desired trajectory. NaN for a
    joint whose initial trajectory already equals the desired one.
    """
    before = rms_difference(initial, desired, gait)
    after = rms_difference(adapted, desired, gait)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(before > 1e-12, (after - before) / before, np.nan)
