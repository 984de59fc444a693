"""Joint-space controllers: PD position control and cascaded impedance control."""

from cogait.control.impedance import ImpedanceGains
from cogait.control.pd import PositionGains

__all__ = ["ImpedanceGains", "PositionGains"]
