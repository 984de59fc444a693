"""Adaptation laws (Jezernik 2004, eqs. 6-20) and their optimisers."""

from cogait.adaptation.base import OPTIMISERS, AdaptationSettings, StrideData
from cogait.adaptation.bounds import ParameterBounds
from cogait.adaptation.direct_dynamics import DirectDynamicsLaw
from cogait.adaptation.impedance import ImpedanceLaw
from cogait.adaptation.inverse_dynamics import InverseDynamicsLaw

__all__ = ["OPTIMISERS", "AdaptationSettings", "DirectDynamicsLaw", "ImpedanceLaw",
           "InverseDynamicsLaw", "ParameterBounds", "StrideData"]
