"""Virtual patients: the active torque of a patient who wants another gait, and treadmill contact."""

from cogait.patient.treadmill import TreadmillContact
from cogait.patient.virtual_patient import VirtualPatient

__all__ = ["TreadmillContact", "VirtualPatient"]
