"""Virtual patients: the active torque of a patient who wants another gait, and the prescribed stance-phase load."""

from cogait.patient.stance_load import PrescribedStanceLoad
from cogait.patient.virtual_patient import VirtualPatient

__all__ = ["PrescribedStanceLoad", "VirtualPatient"]
