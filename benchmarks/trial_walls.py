"""Wall times of `make bench`'s fused 100-stride trial for each law, as one line of JSON on stdout.

{law: [wall ms per trial, ...]} after one untimed trial each (compilation). It uses only ``simulate`` and the
config, so that :mod:`against_revision` can run it in an older checkout of cogait too.
"""

from __future__ import annotations

import json
import sys

try:
    from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
except ImportError:  # before the redesign (issue 9) the parameters lived in cogait.gait
    from cogait.gait.parameterisation import TrajectoryParams
from cogait.devices.lokomat import LokomatConfig, simulate
from cogait.patient.virtual_patient import VirtualPatient

LAWS = ("impedance", "inverse", "direct")
# make bench's patient: Fig. 5's desired gait
FIG5 = TrajectoryParams.from_degrees(a1=1.05, c1=1.0, d1=-4.0, a2=0.95, c2=1.0, d2=-4.0)


def main(trials: int) -> int:
    walls = {}
    for law in LAWS:
        config = LokomatConfig(algorithm=law, patient=VirtualPatient(desired=FIG5), strides=100)
        simulate(config)
        walls[law] = [1e3 * simulate(config).metrics["wall_s"] for _ in range(trials)]
    print(json.dumps(walls))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 15))
