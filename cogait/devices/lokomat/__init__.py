"""The Lokomat-style 4-DOF orthosis with gait-pattern adaptation (Jezernik, Colombo, Morari 2004)."""

from cogait.devices.lokomat.config import LokomatConfig
from cogait.devices.lokomat.result import LokomatResult
from cogait.devices.lokomat.simulate import simulate

__all__ = ["LokomatConfig", "LokomatResult", "simulate"]
