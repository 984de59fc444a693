"""What ``cogait exoskeleton synthesize`` reports: the H-infinity synthesis of the tracking feedback (tracking_lpv),
its certificate between the grid's points (a sample, and a bound over the whole box that proves it), its L2 gain
simulated along the nominal step under the seed's disturbance, with the masses 10 % off, and under the worst-case
sine, and a constant-X design beside it."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from cogait.control.lpv_hinf import certify, synthesize
from cogait.devices.exoskeleton.body import Biped, biped_chain
from cogait.devices.exoskeleton.joints import gait_joints
from cogait.devices.exoskeleton.tracking_check import Disturbance, peak_torques, simulate_step, worst_sine
from cogait.devices.exoskeleton.tracking_lpv import (
    TrackingController,
    TrackingDesign,
    error_plant,
    gait_couplings,
    scheduling,
)

#: the mass errors the simulated gain is checked under (the plant's masses over the model's)
MASS_ERRORS = (0.9, 1.1)
#: the worst-case sine's amplitude [rad/s^2] along its input direction
WORST_SINE_RAD_S2 = 5.0
#: the certificate's sample: six times as fine as the grid solved, and at least 25 points per parameter, which the
#: bound between its points (control.lpv_hinf.certify) needs to prove the default 5 x 5 design for the whole box
CERTIFY_PER_INTERVAL = 6
CERTIFY_PER_AXIS = 25


def certify_sample(grid: int) -> int:
    """The certificate's points per parameter for a design solved on ``grid`` points per parameter."""
    return max(CERTIFY_PER_AXIS, (grid - 1) * CERTIFY_PER_INTERVAL + 1)


@dataclass(frozen=True)
class SynthesisRequest:
    """The design, the disturbance its simulated gain is checked under, and whether a constant-X design is solved
    beside it for comparison."""

    design: TrackingDesign = field(default_factory=TrackingDesign)
    disturbance: Disturbance = field(default_factory=Disturbance)
    compare_constant: bool = True


def _case(check) -> dict:
    return {"l2_gain": check.gain, "tracking_rms_rad": check.tracking_rms_rad,
            "tracking_max_rad": check.tracking_max_rad, "rho_max": check.rho_max,
            "rho_rate_max_share": check.rho_rate_max}


def synthesis_report(request: SynthesisRequest, biped: Biped) -> tuple[TrackingController, dict]:
    """The controller and the report's numbers (the JSON's keys)."""
    from cogait.devices.exoskeleton.pattern import plan_step
    from cogait.devices.exoskeleton.pattern_search import search

    design = request.design
    started = time.perf_counter()
    sched = scheduling(gait_couplings(design, biped), design)
    plant = error_plant(sched, design)
    result = synthesize(plant, design.options)
    controller = TrackingController(design, sched, plant, result)
    certificate = certify(plant, result, per_axis=certify_sample(result.grid))
    report = {"gamma": result.gamma, "feasible": result.feasible, "status": result.status,
              "grid_points": result.grid ** plant.parameters, "grid_per_axis": result.grid,
              "lmi_count": result.lmi_count, "solve_s": result.solve_s, "epsilon": result.margin,
              "max_lmi_eigenvalue_fine_grid": certificate.max_lmi_eigenvalue,
              "fine_grid_per_axis": certificate.points_per_axis,
              "min_x_eigenvalue_fine_grid": certificate.min_x_eigenvalue,
              "certified": certificate.holds,
              "region": result.region, "lmi_bound_box": certificate.box_bound,
              "certified_box": certificate.proven,
              "scheduling": {"parameters": plant.parameters, "explained_variance": sched.explained,
                             "rate_bounds_per_s": sched.rate.tolist()}}
    if result.feasible:
        links = biped_chain(biped, "heel")
        ds, tc = design.gaits[0]
        best = search(ds, tc, biped)
        ref = gait_joints(plan_step(ds, tc, best.x_ed, best.x_sd, biped), biped, 2000.0)
        t = ref.t[::2][:(len(ref.t) - 1) // 2]
        torque = request.disturbance.torques(t, tc, peak_torques(ref, links))
        cases = {"seed_disturbance": _case(simulate_step(controller, links, ref, torque=torque))}
        for scale in MASS_ERRORS:
            name = f"mass_{'plus' if scale > 1 else 'minus'}_{abs(round((scale - 1) * 100))}_percent"
            cases[name] = _case(simulate_step(controller, links, ref, torque=torque, mass_scale=scale))
        hz, direction, frozen = worst_sine(controller)
        sine = WORST_SINE_RAD_S2 * np.sin(2.0 * np.pi * hz * t)[:, None] * direction / np.linalg.norm(direction)
        cases["worst_sine"] = {**_case(simulate_step(controller, links, ref, acceleration=sine)), "hz": hz,
                               "frozen_gain": frozen}
        report["l2_gain_simulated"] = max(c["l2_gain"] for c in cases.values())
        report["l2_cases"] = cases
        report["rho_inside"] = all(c["rho_max"] <= 1.0 and c["rho_rate_max_share"] <= 1.0 for c in cases.values())
        report["tracking_rms_rad"] = cases["seed_disturbance"]["tracking_rms_rad"]
    else:
        report["l2_gain_simulated"] = None
    if request.compare_constant:
        constant = synthesize(plant, replace(design.options, basis="constant"))
        sampled = certify(plant, constant, per_axis=certify_sample(constant.grid))
        report["constant_x"] = {"gamma": constant.gamma, "feasible": constant.feasible,
                                "lmi_count": constant.lmi_count, "solve_s": constant.solve_s,
                                "max_lmi_eigenvalue_fine_grid": sampled.max_lmi_eigenvalue}
    report["wall_s"] = time.perf_counter() - started
    return controller, report
