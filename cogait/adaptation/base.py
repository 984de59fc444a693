"""What every adaptation law is: the stride it sees and the interface it offers.

A law's role signature is ``adapt(stride_data) -> (new_params, diagnostics)``: it is stateless; the only state
that carries from stride to stride is the reference's parameters themselves, passed in ``StrideData.params`` and
returned. The seed's laws are in :mod:`cogait.adaptation.jezernik2004`; the optimisers they use are generic
(:mod:`cogait.adaptation.optim`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class StrideData:
    """One stride as the adaptation sees it.

    ``times_s`` (m,) the phase bins' times from heel strike [s], ``tau_hat`` (m, joints) the estimated active
    torque [N m] (positive toward flexion), ``params`` the reference parameters that were in force,
    ``stride_duration_s`` the stride's duration [s], ``angles`` (m, joints) the joint angles measured at the bins'
    times [rad] where the device reports them (None: a law that needs them takes its reference's).
    """

    times_s: np.ndarray
    tau_hat: np.ndarray
    params: np.ndarray
    stride_duration_s: float
    angles: np.ndarray | None = None


@runtime_checkable
class AdaptationLaw(Protocol):
    """Adapts a reference's parameters after a stride.

    ``adapt(stride_data) -> (new_params, diagnostics)``: stateless; the parameters are the only state that
    carries from stride to stride (in ``StrideData.params`` and back); ``diagnostics`` maps names to floats
    (e.g. the Z factors of a fit).
    """

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]: ...
