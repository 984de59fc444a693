"""A researcher's trial: a stiffer, heavier patient who wants more knee flexion, the inverse-dynamics
law with the seed's steepest descent, a therapist's narrow hip range, and the raw arrays.

Run: python examples/custom_patient.py
Prints how the knee amplitude and the interaction torque evolved, and checks that the bounds held.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.body.anthropometry import Person
from cogait.devices.lokomat import LokomatConfig, simulate
from cogait.devices.lokomat.config import default_adaptation
from cogait.patient.virtual_patient import VirtualPatient


def main() -> dict:
    patient = VirtualPatient(desired=TrajectoryParams.from_degrees(a2=1.1, d2=3.0, d1=-6.0),
                             knee_stiffness_nm_per_rad=120.0, person=Person(body_mass_kg=92.0, height_m=1.86))
    bounds = ParameterBounds(hip_d_deg=(-3.0, 3.0))
    settings = dataclasses.replace(default_adaptation("inverse"), optimiser="steepest_descent", bounds=bounds)
    result = simulate(LokomatConfig(algorithm="inverse", patient=patient, adaptation=settings, seed=7))
    a2 = result.params[:, 3]
    torque = result.active_torque_rms_nm
    print(f"knee amplitude a2: stride 30 {a2[30]:.3f}, stride 60 {a2[60]:.3f}, final {a2[-1]:.3f} (wanted 1.10)")
    print(f"knee interaction torque RMS: first active stride {torque[30, 1]:.2f} N m, last {torque[-1, 1]:.2f} N m")
    print(f"hip offset d1 held at {np.degrees(result.params[-1, 2]):+.2f} deg (wanted -6, allowed >= -3)")
    lower, upper = bounds.arrays()
    assert np.all(result.params >= lower - 1e-12) and np.all(result.params <= upper + 1e-12)
    assert result.metrics["knee_error_change"] < -0.5, result.metrics
    return result.metrics


if __name__ == "__main__":
    main()
