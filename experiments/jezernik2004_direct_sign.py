"""Which sign of eq. (12) makes the seed's direct-dynamics law work (Jezernik 2004, section II-E).

Run: python experiments/jezernik2004_direct_sign.py
Runs the seed's method for the direct law on Table I's ten desired gaits, in the seed's open-loop protocol
and closed loop with its double moving average, the patient at its joints and at its braces: once with
eq. (12) as printed (delta q_ddot = -w M^-1 tau_hat, "open_loop") and once with eq. (11)'s last term
(+w M^-1 tau_hat, "open_loop_eq11"). Both keep eq. (6)'s target +tau_hat for the offsets. Prints mean +- SD
of the four Table I columns.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cogait.devices.lokomat.open_loop import simulate_open_loop
from cogait.devices.lokomat.simulate import simulate
from cogait.sim.reproduce import COLUMNS, DESIRED_TRAJECTORIES, trial_config

READINGS = {"eq. (12) as printed, -M^-1 tau_hat": "open_loop", "eq. (11)'s term, +M^-1 tau_hat": "open_loop_eq11"}
PROTOCOLS = {"open loop": "seed_protocol", "closed loop": "seed_method"}


def run(model: str, configuration: str, coupling: str) -> np.ndarray:
    """The four Table I columns (trials, 4) of the seed's direct law with acceleration model ``model``, the patient
    coupled at its joints or its braces."""
    rows = []
    for i, desired in enumerate(DESIRED_TRAJECTORIES):
        config = trial_config("direct", desired, configuration, i)
        config = dataclasses.replace(config, adaptation=dataclasses.replace(config.adaptation,
                                                                            acceleration_model=model),
                                     patient=dataclasses.replace(config.patient, coupling=coupling))
        result = simulate_open_loop(config) if configuration == "seed_protocol" else simulate(config)
        rows.append([result.metrics[c] for c in COLUMNS])
    return np.array(rows)


def main() -> dict:
    out = {}
    print(f"{'reading':38s} {'protocol':12s} {'patient':8s} " + " ".join(f"{c:>16s}" for c in COLUMNS))
    for label, model in READINGS.items():
        for protocol, configuration in PROTOCOLS.items():
            for coupling in ("joint", "brace"):
                x = 100.0 * run(model, configuration, coupling)
                out[(model, configuration, coupling)] = x
                cells = " ".join(f"{m:+7.1f} ± {s:5.1f} %" for m, s in zip(x.mean(0), x.std(0, ddof=1),
                                                                           strict=True))
                print(f"{label:38s} {protocol:12s} {coupling:8s} {cells}")
    printed = out[("open_loop", "seed_protocol", "joint")]
    assert np.all(printed[:, :2].mean(axis=0) < -90.0), "eq. (12) as printed converges in the open-loop protocol"
    for key, x in out.items():
        grows = x[:, :2].mean(axis=0) > 0.0
        assert np.any(grows) if key[0] == "open_loop_eq11" else not np.any(grows), key
    return {" ".join(key): x.mean(axis=0).tolist() for key, x in out.items()}


if __name__ == "__main__":
    main()
