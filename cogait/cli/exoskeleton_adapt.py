"""``cogait exoskeleton adapt``: the step adaptation of seed 001 (section V) toward a virtual patient (section VI,
eq. 22), step by step, each step's walking pattern chosen by the ZMP criterion.

    cogait exoskeleton adapt --nominal "Ds=0.5,Tc=0.9" --patient "Ds=0.54,Tc=0.86" --steps 4 --json adapt.json

prints each step's D_s and T_c; ``--json`` writes ``final`` {``Ds``, ``Tc``}, ``history`` (per step),
``zmp_margin_min_m``, ``wall_s`` (cogait_version, git_commit and config first); ``--figures DIR`` the left shin's
angle over the steps, nominal, patient-desired, adapted and actual (cf. Fig. 8).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cogait.cli import scenario
from cogait.cli.parsing import JsonOutput, check_output_paths, int_at_least, strict_float
from cogait.cli.scenario import dump_toml
from cogait.errors import ConfigError
from cogait.mapping import to_mapping


def gait_option(option: str):
    """An argparse type for a gait option, "Ds=M,Tc=S" (each once): [D_s, T_c]; a bad one is one clear line."""
    def parse(text: str) -> list[float]:
        fields, parts = {}, text.split(",")
        for part in parts:
            key, _, value = part.partition("=")
            try:
                fields[key.strip()] = strict_float(value)  # no digit groups, NaN or infinity
            except ValueError:
                fields = {}
                break
        if set(fields) != {"Ds", "Tc"} or len(parts) != 2:  # each once
            raise argparse.ArgumentTypeError(str(ConfigError(option, text, '"Ds=M,Tc=S", e.g. "Ds=0.5,Tc=0.9"',
                                                             "m, s")))
        return [fields["Ds"], fields["Tc"]]

    return parse


def register(verbs) -> None:
    """Adds the ``adapt`` verb to ``cogait exoskeleton``."""
    p = verbs.add_parser("adapt", help="adapt the step's length and period to a virtual patient",
                         description="Seed 001's direct-dynamics adaptation of D_s and T_c (eqs. 19-21) from the "
                                     "active torque of eq. (22)'s virtual patient at five points a step.")
    p.add_argument("--nominal", type=gait_option("--nominal"), default=None, metavar='"Ds=M,Tc=S"',
                   help='the gait the adaptation starts from (default "Ds=0.5,Tc=0.9")')
    p.add_argument("--patient", type=gait_option("--patient"), default=None, metavar='"Ds=M,Tc=S"',
                   help='the gait the virtual patient wants (default "Ds=0.54,Tc=0.86", section VI)')
    p.add_argument("--steps", type=int_at_least("--steps", 1), default=None, metavar="N",
                   help="steps walked (default 4)")
    p.add_argument("--figures", type=Path, default=None, metavar="DIR",
                   help="write adapt_shin.png: the left shin's angle over the steps walked, nominal, patient-desired, "
                        "adapted and actual (cf. the seed's Fig. 8)")
    scenario.add_request_options(p, "AdaptRequest", "settings.omega=0.5")
    p.set_defaults(handler=run_adapt)


def run_adapt(args: argparse.Namespace) -> int:
    from cogait.devices.exoskeleton.adaptation_law import AdaptRequest, adapt_walk
    from cogait.devices.exoskeleton.body import table1_biped
    from cogait.provenance import stamp

    data = scenario.layered(args.config, {"nominal": args.nominal, "patient": args.patient, "steps": args.steps},
                            args.overrides)
    request = scenario.build(AdaptRequest, data, "")
    if args.dump_config:
        print(dump_toml(to_mapping(request), "cogait exoskeleton adapt request, resolved (cogait exoskeleton adapt "
                                             "--config FILE)"))
        return 0
    check_output_paths(args.json, args.figures)
    output = JsonOutput(args.json)
    started = time.perf_counter()
    result = adapt_walk(request.nominal, request.patient, request.steps, request.settings, table1_biped(),
                        request.shape)
    wall = time.perf_counter() - started
    for h in result["history"]:
        output.show(f"step {h['step']}: D_s {h['Ds']:.4f} m, T_c {h['Tc']:.4f} s, least ZMP margin "
                    f"{h['zmp_margin_min_m'] * 1e3:.1f} mm")
    final = result["final"]
    output.show(f"patient D_s {request.patient[0]:g} m, T_c {request.patient[1]:g} s: after {request.steps} steps "
                f"{100 * (final['Ds'] / request.patient[0] - 1):+.2f} % and "
                f"{100 * (final['Tc'] / request.patient[1] - 1):+.2f} % off, in {wall:.1f} s")
    if args.figures is not None:
        from cogait.devices.exoskeleton.adaptation_figures import fig8
        from cogait.devices.exoskeleton.step_adaptation import Gait, optimal_gait

        first = result["history"][0]
        patient, _ = optimal_gait(*request.patient, table1_biped(), request.shape)
        path = fig8(result["history"], Gait(first["Ds"], first["Tc"], first["x_ed"], first["x_sd"]), patient,
                    result["patient_stiffness_nm_per_rad"], table1_biped(), request.shape,
                    args.figures / "adapt_shin.png", request.steps, request.settings.alignment)
        output.show(f"wrote {path}")
    output.write({**stamp(to_mapping(request)), **result, "wall_s": wall})
    return 0
