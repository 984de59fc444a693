"""Why the seed's inverse-dynamics law first improves the knee, then undoes it (Jezernik 2004, section II-D).

Run: python experiments/jezernik2004_inverse_knee.py [out_dir]
In the seed's open-loop protocol, on Table I's ten desired gaits with the patient at its joints, the seed's
method (eq. 7's full model, six parameters, steepest descent K = 10, w = 0.1) is run as printed and with one
thing changed at a time: the period c held at 1, eq. (7)'s quasi-static part only. Then the stride-to-stride
map p -> p_next of the law is linearised at the desired gait (open_loop.stride_map_jacobian) with the fit
restricted to subsets of the parameters: an eigenvalue above one is a mode that grows every stride. Writes
``inverse_knee.png`` (default out/experiments/): the mean knee error change over strides, and the largest
eigenvalue per subset and model.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.metrics import relative_error_change
from cogait.devices.lokomat.open_loop import simulate_open_loop, stride_map_jacobian
from cogait.gait.nominal import NominalGait
from cogait.patient.virtual_patient import VirtualPatient
from cogait.sim.reproduce import DESIRED_TRAJECTORIES, trial_config

COUPLING = "joint"  # the law's own behaviour, without the braces' cross-coupling (README)
HELD = (1.0, 1.0)
NO_OFFSET = (0.0, 0.0)
VARIANTS = {  # label: changes to the seed's settings
    "seed's method (eq. 7 full, six parameters)": {},
    "period c held at 1": {"bounds": ParameterBounds(hip_c=HELD, knee_c=HELD)},
    "eq. (7)'s quasi-static part": {"torque_model": "quasi_static"},
}
#: parameter subsets the fit may move (the others held by their bounds), for the stride map's eigenvalues
SUBSETS = {
    "a2": {"hip_a": HELD, "hip_c": HELD, "knee_c": HELD, "hip_d_deg": NO_OFFSET, "knee_d_deg": NO_OFFSET},
    "a1, a2": {"hip_c": HELD, "knee_c": HELD, "hip_d_deg": NO_OFFSET, "knee_d_deg": NO_OFFSET},
    "a2, d2": {"hip_a": HELD, "hip_c": HELD, "knee_c": HELD, "hip_d_deg": NO_OFFSET},
    "a, d": {"hip_c": HELD, "knee_c": HELD},
    "all six": {},
}


def knee_error_curves(changes: dict) -> np.ndarray:
    """Knee error change per stride (trials, strides + 1) of the seed's inverse law with ``changes``."""
    gait = NominalGait()
    curves = []
    for i, desired in enumerate(DESIRED_TRAJECTORIES):
        config = trial_config("inverse", desired, "seed_protocol", i)
        config = dataclasses.replace(config, adaptation=dataclasses.replace(config.adaptation, **changes),
                                     patient=dataclasses.replace(config.patient, coupling=COUPLING))
        result = simulate_open_loop(config)
        want = config.patient.walked
        curves.append([relative_error_change(TrajectoryParams(), TrajectoryParams.from_array(p), want, gait)[1]
                       for p in result.params])
    return np.array(curves)


def largest_eigenvalue(subset: dict, torque_model: str) -> float:
    """max |eig| of the seed's inverse law's stride map at the nominal gait, a patient wanting it."""
    config = trial_config("inverse", DESIRED_TRAJECTORIES[0], "seed_protocol", 0)
    settings = dataclasses.replace(config.adaptation, torque_model=torque_model, bounds=ParameterBounds(**subset))
    config = dataclasses.replace(config, patient=VirtualPatient(), adaptation=settings)
    return float(np.max(np.abs(np.linalg.eigvals(stride_map_jacobian(config, TrajectoryParams().pack(), 1e-6)))))


def main(out_dir: str = "out/experiments") -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = {label: 100.0 * knee_error_curves(changes) for label, changes in VARIANTS.items()}
    onset = trial_config("inverse", DESIRED_TRAJECTORIES[0], "seed_protocol", 0).patient.onset_stride
    for label, x in curves.items():
        mean = x.mean(axis=0)
        print(f"{label:44s} knee error change, strides after onset: +20 {mean[onset + 20]:+6.1f} %, "
              f"+70 {mean[-1]:+6.1f} %")
    eigen = {model: {name: largest_eigenvalue(subset, model) for name, subset in SUBSETS.items()}
             for model in ("full", "quasi_static")}
    for model, values in eigen.items():
        print(f"largest |eigenvalue| of the stride map, {model:12s}: "
              + ", ".join(f"{name} {v:.4f}" for name, v in values.items()))

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4))
    strides = np.arange(next(iter(curves.values())).shape[1]) - onset
    for label, x in curves.items():
        ax.plot(strides, x.mean(axis=0), label=label)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set(xlim=(0, strides[-1]), xlabel="strides since the patient's onset", ylabel="knee error change [%]",
           title="A  seed's inverse law, open-loop protocol (mean of 10 gaits)")
    ax.legend(fontsize=8)
    width = 0.38
    positions = np.arange(len(SUBSETS))
    for shift, (model, values) in zip((-width / 2, width / 2), eigen.items(), strict=True):
        bx.bar(positions + shift, list(values.values()), width, label=f"eq. (7) {model.replace('_', '-')}")
    bx.axhline(1.0, color="k", lw=0.8, ls="--")
    bx.set(xticks=positions, xticklabels=list(SUBSETS), ylim=(0.6, 1.05), xlabel="parameters the fit may move",
           ylabel="largest |eigenvalue| per stride", title="B  stride-to-stride map at the desired gait")
    bx.legend(fontsize=8)
    fig.tight_layout()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "inverse_knee.png", dpi=110)
    plt.close(fig)
    assert eigen["full"]["all six"] > 1.0 > eigen["full"]["a2"], "a2 alone is stable, the coupled fit is not"
    assert max(eigen["quasi_static"].values()) < 1.0, "without eq. (7)'s inertial terms no mode grows"
    return {"eigenvalues": eigen, "knee_final": {k: float(v.mean(axis=0)[-1]) for k, v in curves.items()}}


if __name__ == "__main__":
    main(*sys.argv[1:])
