"""``cogait exoskeleton pattern``: the walking pattern of seed 001 (section II) for a step length and period, with
the (x_ed, x_sd) that minimise eq. (6)'s J.

    cogait exoskeleton pattern --Ds 0.5 --Tc 0.9 --json pattern.json
    cogait exoskeleton pattern --Ds 0.45 --Tc 0.9 --optimiser seed --rate 0.05 --start 0.15,0.2

prints a short summary; ``--json`` writes ``x_ed``, ``x_sd``, ``J``, ``zmp_margin_min_m``, the search's path and
evaluations, ``wall_s`` (cogait_version, git_commit and config first); ``--figures DIR`` the J surface and the
chosen step's ZMP.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cogait.cli import scenario
from cogait.cli.parsing import JsonOutput, check_output_paths, choice, finite_float, note, strict_float
from cogait.cli.scenario import dump_toml
from cogait.errors import ConfigError
from cogait.mapping import to_mapping


def register(verbs) -> None:
    """Adds the ``pattern`` verb to ``cogait exoskeleton``."""
    from cogait.devices.exoskeleton.pattern_search import OPTIMISERS

    p = verbs.add_parser("pattern", help="the walking pattern whose ZMP stays nearest the support's centre",
                         description="Generate seed 001's walking pattern (foot and hip trajectories after Huang "
                                     "et al. 2001, cubic splines, the legs' inverse kinematics) and choose the "
                                     "hip's x_ed, x_sd by steepest descent on eq. (6)'s ZMP criterion.")
    p.add_argument("--Ds", type=finite_float("--Ds", "m"), default=None, metavar="M",
                   help="step length in m (default 0.5)")
    p.add_argument("--Tc", type=finite_float("--Tc", "s"), default=None, metavar="S",
                   help="step period in s (default 0.9)")
    p.add_argument("--optimiser", type=choice("--optimiser", OPTIMISERS), default=None,
                   metavar="{" + ",".join(OPTIMISERS) + "}",
                   help="projected descent with a line search along the Gauss-Newton direction (default) or "
                        "along the gradient, or the seed's eq. (7) with its perpendicular rule")
    p.add_argument("--rate", type=finite_float("--rate", ""), default=None, metavar="ETA",
                   help="eq. (7)'s eta (default 10: the gradient line search's first try; the seed's rule needs "
                        "about 0.05; the Gauss-Newton direction tries its whole step first)")
    p.add_argument("--start", type=_start, default=None, metavar="X_ED,X_SD",
                   help="where the search starts, in m (default: the box's centre, 0.25 D_s each)")
    p.add_argument("--figures", type=Path, default=None, metavar="DIR",
                   help="write pattern_J.png (J over the box, the search's path), pattern_J_fixed_height.png and "
                        "pattern_J_empirical_height.png (J's surfaces over D_s and T_c, cf. Figs. 4-5) and "
                        "pattern_zmp.png (the chosen step's ZMP and support polygon, a stick figure)")
    scenario.add_request_options(p, "PatternRequest", "shape.hip_dip_m=0.03")
    p.set_defaults(handler=run_pattern)


def _start(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return strict_float(parts[0]), strict_float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(str(ConfigError("--start", text, "two numbers X_ED,X_SD", "m"))) from None


def build_request(args: argparse.Namespace):
    """The PatternRequest the options describe: the --config file, then the explicit options, then --set."""
    from cogait.devices.exoskeleton.pattern_search import PatternRequest

    x_ed, x_sd = args.start if args.start is not None else (None, None)
    data = scenario.layered(args.config, {"Ds": args.Ds, "Tc": args.Tc, "optimiser": args.optimiser,
                                          "rate": args.rate, "start_x_ed_m": x_ed, "start_x_sd_m": x_sd},
                            args.overrides)
    return scenario.build(PatternRequest, data, "")


def run_pattern(args: argparse.Namespace) -> int:
    from cogait.devices.exoskeleton.body import table1_biped
    from cogait.devices.exoskeleton.pattern import hip_height_max
    from cogait.devices.exoskeleton.pattern_search import search
    from cogait.provenance import stamp

    request = build_request(args)
    if args.dump_config:
        print(dump_toml(to_mapping(request), "cogait exoskeleton pattern request, resolved (cogait exoskeleton "
                                             "pattern --config FILE)"))
        return 0
    check_output_paths(args.json, args.figures)
    output = JsonOutput(args.json)
    biped = table1_biped()
    hip_height_max(request.Ds, request.Tc, biped)  # a step the legs cannot span: ConfigError before the search
    started = time.perf_counter()
    result = search(request.Ds, request.Tc, biped, request.start, request.optimiser, request.rate,
                    shape=request.shape)
    wall = time.perf_counter() - started
    c = result.criterion
    payload = {"x_ed": result.x_ed, "x_sd": result.x_sd, "J": c.J, "feasible": c.feasible,
               "zmp_margin_min_m": c.margin_min_m if c.feasible else None, "converged": result.converged,
               "iterations": len(result.path) - 1, "evaluations": result.evaluations,
               "path": result.path.tolist(), "notes": result.notes, "wall_s": wall}
    output.show(f"pattern D_s {request.Ds:g} m, T_c {request.Tc:g} s ({request.optimiser}): x_ed {result.x_ed:.4f} m, "
                f"x_sd {result.x_sd:.4f} m, J {c.J:.3e} m^2, least ZMP margin "
                + (f"{c.margin_min_m * 1e3:.1f} mm" if c.feasible else "n/a (no pattern)")
                + f"; {len(result.path) - 1} steps, {result.evaluations} evaluations in {wall:.2f} s")
    for line in result.notes:
        note(line)
    if args.figures is not None:
        from cogait.devices.exoskeleton.pattern_figures import pattern_figures

        for path in pattern_figures(request.Ds, request.Tc, result, biped, request.shape, args.figures):
            output.show(f"wrote {path}")
    output.write({**stamp(to_mapping(request)), **payload})
    return 0
