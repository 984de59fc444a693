"""The gait-pattern adaptation of Jezernik, Colombo & Morari 2004: eq. (5)'s parameterisation, the three laws
(inverse dynamics, eqs. 6-10; direct dynamics, 11-14; impedance control, 17-20), their residuals and
reference-torque model, the shared period (c coupling), the range of motion and the therapist's bounds."""

from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.adaptation.jezernik2004.direct_dynamics import DirectDynamicsLaw
from cogait.adaptation.jezernik2004.impedance import ImpedanceLaw
from cogait.adaptation.jezernik2004.inverse_dynamics import InverseDynamicsLaw
from cogait.adaptation.jezernik2004.parameterisation import PARAM_NAMES, TrajectoryParams
from cogait.adaptation.jezernik2004.settings import OPTIMISERS, AdaptationSettings

__all__ = ["OPTIMISERS", "PARAM_NAMES", "AdaptationSettings", "DirectDynamicsLaw", "ImpedanceLaw",
           "InverseDynamicsLaw", "ParameterBounds", "TrajectoryParams"]
