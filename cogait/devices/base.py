"""What every device is, simulated or real: sensors to read, a command to write, one control period at a time.

The same loop, safety supervisor and recorder drive any of them (the runtime) and the offline stride loop
feeds on their samples; none of those knows whether the device is simulated.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Device(Protocol):
    """A device stepped one control period at a time.

    ``read_sensors()`` returns the measured signals of the current period (named by the device's layouts),
    ``write_command(command)`` sets the drive command held over the next period, ``step()`` lets one control
    period pass (real hardware waits for its clock; a simulation integrates its plant), and ``enable()`` /
    ``disable()`` switch the drives on and off (disabled, a device's drives hold no torque).
    """

    control_period_s: float

    def read_sensors(self) -> dict[str, np.ndarray]: ...

    def write_command(self, command: np.ndarray) -> None: ...

    def step(self) -> None: ...

    def enable(self) -> None: ...

    def disable(self) -> None: ...

    def brake(self) -> None: ...


class DriveSwitch:
    """The drives' switch every simulated device shares: :meth:`enable`, :meth:`disable` and :meth:`brake` of
    :class:`Device`. A device writes a command only while ``_enabled`` and holds its joints still while
    ``_braked``; switching the drives off clears the command it holds over the period (:meth:`_hold_nothing`,
    the device's own)."""

    _enabled = False
    _braked = False

    def _hold_nothing(self) -> None:
        """Clear the command the drives hold over the next period."""
        raise NotImplementedError

    def enable(self) -> None:
        """Switch the drives on (and release the brakes)."""
        self._enabled = True
        self._braked = False

    def disable(self) -> None:
        """Switch the drives off: no command from the next period on."""
        self._enabled = False
        self._hold_nothing()

    def brake(self) -> None:
        """Switch the drives off and engage the brakes."""
        self.disable()
        self._braked = True

    @property
    def braked(self) -> bool:
        return self._braked
