"""``cogait demo``: the default bilateral trial, impedance algorithm, on the seed's Fig. 5 patient.

The patient wants a1 = 1.05, c1 = 1, d1 = -4 deg, a2 = 0.95, c2 = 1, d2 = -4 deg (Jezernik 2004,
section III); 100 strides. Prints the summary, writes ``<out>/demo.json`` and ``<out>/demo_fig*.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.cli.lokomat import format_summary
from cogait.cli.parsing import check_output_paths, int_at_least, note, say
from cogait.cli.scenario import dump_toml

#: The desired motion of the seed's Fig. 5 example (d in degrees).
FIG5_PATIENT_DEG = {"a1": 1.05, "c1": 1.0, "d1": -4.0, "a2": 0.95, "c2": 1.0, "d2": -4.0}
DEMO_STRIDES = 100


def register(subparsers) -> None:
    """Add ``demo``."""
    d = subparsers.add_parser("demo", help="run the default trial and write its figures",
                              description="Impedance-control adaptation, 100 strides, on the seed's "
                                          "Fig. 5 patient; writes <out>/demo.json and the figures.")
    d.add_argument("--out", type=Path, default=Path("out"), metavar="DIR",
                   help="output folder (default: out)")
    d.add_argument("--seed", type=int_at_least("--seed", 0), default=0, metavar="N",
                   help="random seed (default: 0)")
    d.add_argument("--dump-config", action="store_true", help="print the demo's scenario as TOML and exit")
    d.set_defaults(handler=run_demo)


def demo_config(seed: int):
    """The demo's trial: the impedance law, the seed's Fig. 5 patient, 100 strides."""
    from cogait.devices.lokomat.config import LokomatConfig
    from cogait.patient.virtual_patient import VirtualPatient

    desired = TrajectoryParams.from_degrees(**FIG5_PATIENT_DEG)
    return LokomatConfig(algorithm="impedance", patient=VirtualPatient(desired=desired), strides=DEMO_STRIDES,
                         seed=seed)


def run_demo(args: argparse.Namespace) -> int:
    """Simulate, print the summary, write the figures and then the JSON."""
    config = demo_config(args.seed)
    if args.dump_config:
        say(dump_toml(config.to_mapping()))
        return 0
    json_path = args.out / "demo.json"
    check_output_paths(figures_dir=args.out, figures_option="--out")
    check_output_paths(json_path, json_option="--out")
    from cogait.devices.lokomat.simulate import simulate

    result = simulate(config, record=False)
    say(format_summary(result.metrics))
    for text in result.metrics["diagnostics"]["notes"]:
        note(text)
    for path in result.plot(args.out, prefix="demo_"):
        say(f"wrote {path}")
    result.to_json(json_path)
    say(f"wrote {json_path}")
    return 0
