"""The seed's Fig. 5 patient in the Lokomat with the impedance-control law (Jezernik 2004).

Run: python examples/fig5_impedance.py [out_dir]
Prints the metrics, writes the three trial figures, and checks that the reference moved most of the
way to what the patient wants.
"""

from __future__ import annotations

import sys
from pathlib import Path

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat import LokomatConfig, simulate
from cogait.patient.virtual_patient import VirtualPatient


def main(out_dir: str = "out/examples") -> dict:
    desired = TrajectoryParams.from_degrees(a1=1.05, c1=1.0, d1=-4.0, a2=0.95, c2=1.0, d2=-4.0)
    result = simulate(LokomatConfig(algorithm="impedance", patient=VirtualPatient(desired=desired)))
    m = result.metrics
    print(f"hip error {100 * m['hip_error_change']:+.1f} %, knee error {100 * m['knee_error_change']:+.1f} %, "
          f"interaction torque hip {100 * m['hip_torque_change']:+.1f} %, knee {100 * m['knee_torque_change']:+.1f} %")
    for path in result.plot(Path(out_dir), prefix="fig5_impedance_"):
        print(f"wrote {path}")
    # Known bound: the seed reached -42.5 % (hip) / -20.4 % (knee); cogait's goal is -80 % / -60 %.
    assert m["hip_error_change"] < -0.8 and m["knee_error_change"] < -0.6, m
    return m


if __name__ == "__main__":
    main(*sys.argv[1:])
