"""Reference trajectories: the nominal physiological gait and its parameterisation (Jezernik 2004, eq. 5)."""

from cogait.gait.nominal import NominalGait, fourier_series
from cogait.gait.parameterisation import (
    JOINTS,
    PARAM_NAMES,
    TrajectoryParams,
    reference_with_jacobian,
)

__all__ = [
    "JOINTS",
    "PARAM_NAMES",
    "NominalGait",
    "TrajectoryParams",
    "fourier_series",
    "reference_with_jacobian",
]
