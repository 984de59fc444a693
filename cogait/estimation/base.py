"""What every stride-synchronous estimator is: a profile in, an estimate out, with explicit state."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Estimator(Protocol):
    """Estimates the patient's active torque per phase bin from one stride's measured profile.

    ``update(measured, reference_torque, state) -> (tau_hat, new_state)``: ``measured`` (bins, joints) [N m] is
    the stride's mean measured torque per phase bin, ``reference_torque`` what the device's model expects
    along the reference (None for estimators with ``uses_reference_torque`` False), ``tau_hat`` the estimate
    [N m], positive toward flexion. The state starts as ``init_state(shape)``.
    """

    uses_reference_torque: bool

    def init_state(self, shape: tuple[int, ...]): ...

    def update(self, measured: np.ndarray, reference_torque: np.ndarray | None, state): ...


class GivenTorque:
    """The estimator of a protocol that hands over the active torque itself (the seed's open-loop protocol):
    the estimate is the profile it is given."""

    uses_reference_torque = False

    def init_state(self, shape: tuple[int, ...]) -> dict:
        """No state is needed."""
        return {}

    def update(self, measured: np.ndarray, reference_torque: np.ndarray | None, state: dict):
        """(a copy of measured, state): the stride loop reuses its profile's buffer."""
        return measured.copy(), state
