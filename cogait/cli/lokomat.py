"""``cogait lokomat simulate``: one closed-loop trial of the Lokomat-style orthosis.

    cogait lokomat simulate --algorithm impedance \\
        --patient "a1=1.05,c1=1.0,d1=-4,a2=0.95,c2=1.0,d2=-4" --strides 100 --seed 0 --json out.json

prints a summary of the metrics; ``--json`` writes ``result.metrics`` and ``--figures DIR`` the trial
figures (PNG).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from cogait.adaptation.jezernik2004.parameterisation import PARAM_NAMES
from cogait.adaptation.jezernik2004.settings import OPTIMISERS
from cogait.cli import scenario
from cogait.cli.parsing import (
    JsonOutput,
    check_output_paths,
    choice,
    finite_float,
    int_at_least,
    note,
    patient_type,
    say,
)
from cogait.devices.lokomat.config import ALGORITHMS, CONTROLLERS, LokomatConfig, default_adaptation
from cogait.errors import ConfigError
from cogait.estimation.active_torque import ESTIMATORS
from cogait.patient.virtual_patient import COUPLINGS

#: LokomatConfig / AdaptationSettings field -> the option a user typed, for error messages.
_OPTION_OF_FIELD = {"strides": "--strides", "stride_period_s": "--stride-period", "seed": "--seed",
                    "extent_w": "--extent", "algorithm": "--algorithm", "estimator": "--estimator",
                    "optimiser": "--optimiser", "controller": "--controller"}


PROTOCOLS = ("closed_loop", "open_loop")


def _metavar(choices: tuple[str, ...]) -> str:
    return "{" + ",".join(choices) + "}"


def add_trial_options(p: argparse.ArgumentParser, strides: int = 100) -> None:
    """Options shared by ``lokomat simulate`` (and usable by other trial commands).

    Options left out keep what the ``--config`` file (or LokomatConfig's defaults) says; ``--set``
    overrides come last."""
    p.add_argument("--config", type=Path, default=None, metavar="TOML",
                   help="scenario file (TOML) with any LokomatConfig fields; see cogait.cli.scenario")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario field, e.g. --set patient.hip_stiffness_nm_per_rad=200 "
                        "(repeatable; applied last)")
    p.add_argument("--algorithm", type=choice("--algorithm", ALGORITHMS), default=None,
                   metavar=_metavar(ALGORITHMS), help=f"adaptation algorithm (default: {LokomatConfig.algorithm})")
    p.add_argument("--controller", type=choice("--controller", CONTROLLERS), default=None,
                   metavar=_metavar(CONTROLLERS),
                   help="the orthosis's controller, chosen apart from the law (default: impedance for the impedance "
                        "law, position control for the others)")
    p.add_argument("--patient", type=patient_type, default=None, metavar="a1=..,c1=..,d1=..",
                   help="the patient's desired gait, comma-separated a1,c1,d1,a2,c2,d2 (d in deg; "
                        "keys left out stay nominal 1, 1, 0)")
    p.add_argument("--coupling", type=choice("--coupling", COUPLINGS), default=None, metavar=_metavar(COUPLINGS),
                   help="how the virtual patient pushes: joint (default), a spring-damper at each joint; brace, "
                        "a spring-damper at each brace (the seed's), acting as a force at the cuff on both joints")
    p.add_argument("--strides", type=int_at_least("--strides", 1), default=None, metavar="N",
                   help=f"number of strides (default: {strides})")
    p.add_argument("--seed", type=int_at_least("--seed", 0), default=None, metavar="N",
                   help="random seed: patient's segments and sensor noise (default: 0)")
    p.add_argument("--estimator", type=choice("--estimator", ESTIMATORS), default=None,
                   metavar=_metavar(ESTIMATORS),
                   help=f"interaction-torque estimator (default: {LokomatConfig.estimator})")
    p.add_argument("--optimiser", type=choice("--optimiser", OPTIMISERS), default=None,
                   metavar=_metavar(OPTIMISERS),
                   help="per-stride minimiser (default: "
                        + ", ".join(sorted({default_adaptation(a).optimiser for a in ALGORITHMS[1:]})) + ")")
    p.add_argument("--extent", type=finite_float("--extent", nonnegative=True), default=None, metavar="W",
                   help="extent of adaptation w (for direct, of a and c; default per algorithm: "
                        + ", ".join(f"{a} {default_adaptation(a).extent_w:g}" for a in ALGORITHMS[1:])
                        + "; with --estimator double_moving_average: "
                        + ", ".join(f"{a} {default_adaptation(a, 'double_moving_average').extent_w:g}"
                                    for a in ALGORITHMS[1:]) + ")")
    p.add_argument("--stride-period", type=finite_float("--stride-period", "s", positive=True), default=None,
                   metavar="SECONDS", help="nominal stride period in s (default: 2.0)")


def register(subparsers) -> None:
    """Add ``lokomat`` with its verb ``simulate``."""
    device = subparsers.add_parser("lokomat", help="Lokomat-style orthosis (Jezernik et al. 2004)",
                                   description="Lokomat-style 4-DOF treadmill orthosis.")
    verbs = device.add_subparsers(dest="verb", metavar="VERB", required=True)
    sim = verbs.add_parser("simulate", help="simulate one trial with gait-pattern adaptation",
                           description="Simulate one bilateral trial: 1-kHz control, an estimate of the "
                                       "patient's interaction torque and an adaptation of the reference "
                                       "trajectory after every stride.")
    add_trial_options(sim)
    sim.add_argument("--protocol", type=choice("--protocol", PROTOCOLS), default="closed_loop",
                     metavar=_metavar(PROTOCOLS),
                     help="closed_loop (default): orthosis, controller, sensors and estimator simulated at 1 kHz; "
                          "open_loop: the seed's protocol for its inverse and direct laws, the true interaction "
                          "torque fed to the law each stride")
    sim.add_argument("--json", type=Path, default=None, metavar="PATH",
                     help="write the metrics as JSON, with cogait's version, the git commit and the resolved "
                          "config ('-': to standard output, the summary then on stderr)")
    sim.add_argument("--dump-config", action="store_true",
                     help="print the resolved scenario as TOML (a --config file for this trial) and exit")
    sim.add_argument("--figures", type=Path, default=None, metavar="DIR",
                     help="write the trial figures (PNG) into DIR")
    sim.set_defaults(handler=run_simulate)


def scenario_mapping(args: argparse.Namespace) -> dict:
    """The scenario as a mapping: the --config file, then the explicit options, then --set."""
    def option(name: str):
        return getattr(args, name, None)  # demo's namespace has only some of them

    patient = option("patient")
    return scenario.layered(option("config"), {
        "algorithm": option("algorithm"), "controller": option("controller"), "strides": option("strides"),
        "seed": option("seed"), "stride_period_s": option("stride_period"), "estimator": option("estimator"),
        "patient.desired": None if patient is None else patient.to_degrees(), "patient.coupling": option("coupling"),
        "adaptation.optimiser": option("optimiser"), "adaptation.extent_w": option("extent")},
        getattr(args, "overrides", []))


def build_config(args: argparse.Namespace) -> LokomatConfig:
    """The LokomatConfig the options describe; ConfigError names the option at fault."""
    try:
        return scenario.lokomat_config(scenario_mapping(args))
    except ConfigError as e:
        option = _OPTION_OF_FIELD.get(e.field.removeprefix("adaptation."))
        if option is None or getattr(args, "config", None) is not None or args.overrides:
            raise
        raise ConfigError(option, e.value, e.allowed, e.unit) from None


def _percent(x) -> str:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return "n/a"
    return f"{100.0 * x:+.1f} %" if math.isfinite(x) else "n/a"


def _number(x, fmt: str) -> str:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return "n/a"
    return format(x, fmt) if math.isfinite(x) else "n/a"


def format_summary(metrics: dict) -> str:
    """A short plain-text table of a trial's metrics (changes in %, d in deg, timing)."""
    from cogait.devices.lokomat.figures import describe

    lines = [describe(metrics)]
    lines.append(f"{metrics.get('strides', '?')} strides, {_number(metrics.get('simulated_s'), '.1f')} s "
                 f"simulated in {_number(metrics.get('wall_s'), '.3f')} s "
                 f"(real-time factor {_number(metrics.get('real_time_factor'), '.0f')}x; "
                 f"JIT compile {_number(metrics.get('compile_s'), '.2f')} s)")
    lines.append("")
    lines.append(f"{'change':<42}{'hip':>10}{'knee':>10}")
    rows = (("  error to desired, adapted vs. initial", "error_change"),
            ("  torque RMS, last 10 vs. first active", "torque_change"))
    for label, key in rows:
        hip, knee = (_percent(metrics.get(f"{joint}_{key}")) for joint in ("hip", "knee"))
        lines.append(f"{label:<42}{hip:>10}{knee:>10}")
    lines.append("")
    header = "".join(f"{name + (' [deg]' if name.startswith('d') else ''):>11}" for name in PARAM_NAMES)
    lines.append(f"{'params':<9}{header}")
    for label, key in (("desired", "desired_params"), ("final", "final_params")):
        values = metrics.get(key)
        if isinstance(values, dict):
            row = "".join(f"{_number(values.get(name), '.3f' if name[0] != 'd' else '.2f'):>11}"
                          for name in PARAM_NAMES)
            lines.append(f"{label:<9}{row}")
    return "\n".join(lines)


def trial_notes(config: LokomatConfig) -> list[str]:
    """What a valid config does that its user may not expect: each a sentence for stderr."""
    notes = []
    desired, walked = config.patient.desired, config.patient.walked
    if desired.c1 != desired.c2:
        notes.append(f"the patient's c1 = {desired.c1:g} and c2 = {desired.c2:g} walk as one stride period, "
                     f"c = {walked.c1:g} (their mean), as the reference's are coupled")
    onset = config.patient.onset_stride
    if config.strides <= onset:
        notes.append(f"the patient starts acting at stride {onset}: with {config.strides} strides the torque "
                     f"changes are n/a (give more than {onset} strides)")
    return notes


def run_simulate(args: argparse.Namespace) -> int:
    """Build the config and check the outputs (errors before any work), simulate, print, then write the figures and
    the JSON."""
    from cogait.devices.lokomat.diagnostics import unreachable_wishes
    from cogait.devices.lokomat.open_loop import simulate_open_loop
    from cogait.devices.lokomat.simulate import simulate

    config = build_config(args)
    if args.dump_config:
        header = None
        if args.protocol == "open_loop":  # a CLI option, not a scenario field: say so where it would be lost
            header = ("cogait scenario, resolved; run it with --protocol open_loop (cogait lokomat simulate "
                      "--config FILE --protocol open_loop)")
        say(scenario.dump_toml(config.to_mapping(), *([header] if header else [])))
        return 0
    check_output_paths(args.json, args.figures)
    for text in trial_notes(config) + unreachable_wishes(config):
        note(text)
    result = simulate_open_loop(config) if args.protocol == "open_loop" else simulate(config, record=False)
    output = JsonOutput(args.json)
    output.show(format_summary(result.metrics))
    undefined = [joint for joint in ("hip", "knee") if not math.isfinite(result.metrics[f"{joint}_error_change"])]
    if undefined:
        what = "the error changes are" if len(undefined) == 2 else f"the {undefined[0]} error change is"
        where = "gait" if len(undefined) == 2 else f"{undefined[0]} trajectory"
        note(f"{what} n/a: the patient's desired {where} is the initial (nominal) one")
    for text in result.metrics["diagnostics"]["notes"]:
        note(text)
    if args.figures is not None:
        for path in result.plot(args.figures):
            output.show(f"wrote {path}")
    output.write(result.json_payload())
    return 0


