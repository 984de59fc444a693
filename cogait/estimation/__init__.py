"""Estimators: the active patient torque (Jezernik 2004, section II-D)."""

from cogait.estimation.active_torque import (
    ESTIMATORS,
    DoubleMovingAverage,
    ModelBaseline,
    PassiveBaseline,
    make_estimator,
)

__all__ = ["ESTIMATORS", "DoubleMovingAverage", "ModelBaseline", "PassiveBaseline", "make_estimator"]
