"""What every controller is: a device's measured signals in, its drive command out, once per control period."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Controller(Protocol):
    """A device's controller, stepped once per control period.

    ``command(sensors)`` takes what :meth:`cogait.devices.base.Device.read_sensors` returns and gives the
    command for :meth:`~cogait.devices.base.Device.write_command`, updating the controller's own state
    (filters, integrators, its place on the reference). It sees what a real controller sees: the measured
    signals, its reference and its own model, never the simulated truth.
    """

    def command(self, sensors: dict[str, np.ndarray]) -> np.ndarray: ...
