"""``cogait exoskeleton simulate`` and ``cogait exoskeleton animate``: the closed-loop walk over several steps
(seed 001, sections III-VI), and its stick figure.

    cogait exoskeleton simulate --steps 6 --patient "Ds=0.54,Tc=0.86" --json sim.json
    cogait exoskeleton animate --out walk.gif [--json walk.json]

``simulate`` prints each step's gait, ZMP margin and tracking; ``--json`` writes ``zmp_margin_min_m``,
``tracking_rms_rad``, ``final`` {``Ds``, ``Tc``}, ``events`` (per step), ``steps``, ``simulated_s``, ``wall_s`` (the
walk, as the Lokomat's) and ``compile_s`` (the kernels' compiling or loading, apart; the H-infinity synthesis is in
``synthesis_s``, solved once per design and cached), with cogait_version, git_commit and config first;
``--figures DIR`` writes walk_knee.png, walk_zmp.png and walk_shin.png (cf. Fig. 8). ``animate`` walks the same way
and writes the stick figure (GIF; MP4 where ffmpeg is installed).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cogait.cli import scenario
from cogait.cli.exoskeleton_adapt import gait_option
from cogait.cli.parsing import JsonOutput, check_output_paths, choice, finite_float, int_at_least
from cogait.cli.scenario import dump_toml
from cogait.errors import ConfigError
from cogait.mapping import to_mapping

#: the animation's formats: a GIF (Pillow, always there) or an MP4 (ffmpeg)
ANIMATION_SUFFIXES = (".gif", ".mp4")


def _walk_options(p, example: str) -> None:
    from cogait.devices.exoskeleton.channels import LAWS

    p.add_argument("--steps", type=int_at_least("--steps", 1), default=None, metavar="N",
                   help="steps walked (default 6)")
    p.add_argument("--nominal", type=gait_option("--nominal"), default=None, metavar='"Ds=M,Tc=S"',
                   help='the gait walked first (default "Ds=0.5,Tc=0.9")')
    p.add_argument("--patient", type=gait_option("--patient"), default=None, metavar='"Ds=M,Tc=S"',
                   help="the gait eq. (22)'s virtual patient wants (default: none, a passive patient)")
    p.add_argument("--controller", type=choice("--controller", LAWS), default=None,
                   metavar="{" + ",".join(LAWS) + "}",
                   help="eq. (18)'s H-infinity feedback (default) or a computed-torque PD at its bandwidth")
    scenario.add_request_options(p, "WalkRequest", example)


def register(verbs) -> None:
    """Adds the ``simulate`` and ``animate`` verbs to ``cogait exoskeleton``."""
    p = verbs.add_parser("simulate", help="the closed-loop walk over several steps, adapting to a patient",
                         description="Walk the seven-link exoskeleton step by step: each step's ZMP pattern "
                                     "tracked by the H-infinity (or computed-torque) feedback under eq. (22)'s "
                                     "patient and the seed's disturbance, the heel strike's reset between steps, "
                                     "and the step adaptation at each step's end.")
    _walk_options(p, "mass_scale=1.1")
    p.add_argument("--figures", type=Path, default=None, metavar="DIR",
                   help="write walk_knee.png (the left knee, reference and actual), walk_zmp.png (the ZMP "
                        "against the walked support polygon) and walk_shin.png (the left shin: nominal, "
                        "patient-desired, adapted and actual, cf. Fig. 8)")
    p.set_defaults(handler=run_simulate)
    a = verbs.add_parser("animate", help="the closed-loop walk as a stick figure (cf. Fig. 7)",
                         description="Walk as `simulate` does and write the stick figure with its ZMP.")
    _walk_options(a, "disturbance=\"none\"")
    a.add_argument("--out", type=Path, required=True, metavar="PATH",
                   help="the animation to write: .gif, or .mp4 where ffmpeg is installed")
    a.add_argument("--fps", type=finite_float("--fps", "Hz"), default=25.0, metavar="HZ",
                   help="frames per second (default 25)")
    a.set_defaults(handler=run_animate)


def _request(args: argparse.Namespace, command: str):
    from cogait.devices.exoskeleton.walk import WalkRequest

    data = scenario.layered(args.config, {"steps": args.steps, "nominal": args.nominal, "patient": args.patient,
                                          "controller": args.controller}, args.overrides)
    request = scenario.build(WalkRequest, data, "")
    if args.dump_config:
        print(dump_toml(to_mapping(request), f"cogait exoskeleton {command} request, resolved (cogait exoskeleton "
                                             f"{command} --config FILE)"))
    return request


def _walk(request):
    from cogait.devices.exoskeleton.body import table1_biped
    from cogait.devices.exoskeleton.walk import walk
    from cogait.devices.exoskeleton.walk_report import walk_summary

    result = walk(request, table1_biped())
    return result, walk_summary(result)


def run_simulate(args: argparse.Namespace) -> int:
    from cogait.provenance import stamp

    request = _request(args, "simulate")
    if args.dump_config:
        return 0
    check_output_paths(args.json, args.figures)
    output = JsonOutput(args.json)
    started = time.perf_counter()
    result, summary = _walk(request)
    for e in summary["events"]:
        output.show(f"step {e['step']}: D_s {e['Ds']:.4f} m, T_c {e['Tc']:.4f} s, least ZMP margin "
                    f"{e['zmp_margin_min_m'] * 1e3:.1f} mm, tracking RMS {e['tracking_rms_rad'] * 1e3:.2f} mrad")
    factor = summary["real_time_factor"]
    spent = time.perf_counter() - started
    output.show(f"{summary['steps']} steps, {summary['simulated_s']:.2f} s walked in {spent:.1f} s"
                + (f" (the loop {factor:.0f}x real time)" if factor else ""))
    if args.figures is not None:
        from cogait.devices.exoskeleton.walk_figures import walk_figures

        for path in walk_figures(result, args.figures):
            output.show(f"wrote {path}")
    output.write({**stamp(to_mapping(request)), **summary})
    return 0


def run_animate(args: argparse.Namespace) -> int:
    from matplotlib import animation

    request = _request(args, "animate")
    if args.dump_config:
        return 0
    if args.out.suffix.lower() not in ANIMATION_SUFFIXES:
        raise ConfigError("--out", str(args.out), "a path ending in .gif or .mp4")
    if args.out.suffix.lower() == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise ConfigError("--out", str(args.out), "a .gif (no ffmpeg here for an .mp4)")
    if not 1.0 <= args.fps <= 100.0:
        raise ConfigError("--fps", args.fps, "1 to 100", "Hz")
    check_output_paths(args.out, args.json)
    from cogait.devices.exoskeleton.body import table1_biped
    from cogait.devices.exoskeleton.walk_figures import animate
    from cogait.provenance import stamp

    output = JsonOutput(args.json)
    result, summary = _walk(request)
    path = animate(result, table1_biped(), args.out, args.fps)
    output.show(f"wrote {path}")
    output.write({**stamp(to_mapping(request)), "animation": str(path), "fps": args.fps, **summary})
    return 0
