"""Reference trajectories, generic over devices: the nominal physiological gait and its phase table."""

from cogait.gait.nominal import NominalGait, fourier_series

__all__ = ["NominalGait", "fourier_series"]
