"""``cogait skywalker simulate``: an offline Skywalker trial (the passive leg on the cam-lowered treadmill under the
seed's planner and Cartesian impedance), its metrics, events, figures and JSON.

    cogait skywalker simulate --strides 5 --gains tuned --geometry default \\
        --disturbance "stride=2,t=0.2,hip=10,knee=5,dur=0.05" --figures out/ --json sim.json
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from cogait.cli import scenario
from cogait.cli.parsing import JsonOutput, check_output_paths, choice, int_at_least, note, strict_float
from cogait.cli.scenario import dump_toml
from cogait.devices.skywalker.config import GEOMETRIES, Disturbance, SkywalkerConfig
from cogait.devices.skywalker.gains import GAIN_SETS
from cogait.errors import ConfigError
from cogait.mapping import to_mapping

#: --disturbance's keys, the Disturbance field each sets, and its unit
_DISTURBANCE_KEYS = {"stride": ("stride", ""), "t": ("t_s", "s"), "hip": ("hip_nm", "N m"), "knee": ("knee_nm", "N m"),
                     "dur": ("duration_s", "s")}


def parse_disturbance(text: str) -> Disturbance:
    """``"stride=2,t=0.2,hip=10,knee=5,dur=0.05"`` -> Disturbance (every key required)."""
    allowed = "stride=N,t=S,hip=NM,knee=NM,dur=S (t s after that stride's heel strike, hip and knee N m, dur s)"
    values = {}
    for part in text.split(","):
        key, sep, raw = part.partition("=")
        key = key.strip()
        if not sep or key not in _DISTURBANCE_KEYS or key in values:
            raise ConfigError("--disturbance", text, allowed)
        try:
            values[key] = int(raw) if key == "stride" else strict_float(raw)
        except ValueError:
            raise ConfigError(f"--disturbance {key}", raw.strip(), "an integer" if key == "stride" else
                              "a finite number", _DISTURBANCE_KEYS[key][1]) from None
    if set(values) != set(_DISTURBANCE_KEYS):
        raise ConfigError("--disturbance", text, allowed)
    return Disturbance(**{_DISTURBANCE_KEYS[k][0]: v for k, v in values.items()})


def register(verbs) -> None:
    """Adds the ``simulate`` verb to ``cogait skywalker``."""
    sim = verbs.add_parser("simulate", help="simulate a passive leg walking on the cam-lowered treadmill",
                           description="Simulate the Skywalker offline: the passive leg (Table 2) under the seed's "
                                       "gait-phase planner and Cartesian impedance, at 1 kHz, stride by stride.")
    sim.add_argument("--config", type=Path, default=None, metavar="TOML",
                     help="scenario file (TOML) with any SkywalkerConfig fields (--dump-config writes one)")
    sim.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override one scenario field, e.g. --set hardware.treadmill_mass_kg=30 (repeatable)")
    sim.add_argument("--strides", type=int_at_least("--strides", 1), default=None, metavar="N",
                     help="number of strides (default: 5)")
    sim.add_argument("--gains", type=choice("--gains", tuple(GAIN_SETS)), default=None, metavar="{paper,tuned}",
                     help="impedance gains: Table 2's (paper) or scaled in time (tuned, the default)")
    sim.add_argument("--geometry", type=choice("--geometry", tuple(GEOMETRIES)), default=None,
                     metavar="{default,paper}", help="the hip's height, stroke, foot and raise timing: a geometry "
                                                     "that walks (default) or the seed's numbers (paper)")
    sim.add_argument("--legs", type=choice("--legs", ("1", "2")), default=None, metavar="{1,2}",
                     help="one leg (default), or both sides of the split treadmill, the second half a stride behind")
    sim.add_argument("--disturbance", dest="disturbances", action="append", default=[], type=_disturbance,
                     metavar="stride=N,t=S,hip=NM,knee=NM,dur=S",
                     help="a torque pulse at the hip and knee, t seconds after that stride's heel strike "
                          "(repeatable)")
    sim.add_argument("--tracked", action="store_true",
                     help="run the controller on the 30 Hz camera track fused with the encoders")
    sim.add_argument("--seed", type=int_at_least("--seed", 0), default=None, metavar="N",
                     help="random seed of the heel marker's noise (default: 0)")
    sim.add_argument("--figures", type=Path, default=None, metavar="DIR",
                     help="write the trial figures and the seed's Fig. 9 pair (PNG)")
    sim.add_argument("--json", type=Path, default=None, metavar="PATH",
                     help="write the metrics as JSON with cogait's version, the git commit and the config")
    sim.add_argument("--dump-config", action="store_true",
                     help="print the resolved scenario as TOML (a --config file for this trial) and exit")
    sim.set_defaults(handler=run_simulate)


def _disturbance(text: str) -> Disturbance:
    try:
        return parse_disturbance(text)
    except ConfigError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def build_config(args: argparse.Namespace) -> SkywalkerConfig:
    """The SkywalkerConfig the options describe: the --config file, then the explicit options, then --set."""
    data = scenario.layered(args.config, {
        "strides": args.strides, "gains": args.gains, "geometry": args.geometry, "seed": args.seed,
        "legs": None if args.legs is None else int(args.legs), "tracked": True if args.tracked else None,
        "disturbances": [to_mapping(d) for d in args.disturbances] or None}, args.overrides)
    return scenario.build(SkywalkerConfig, data, "")


def run_simulate(args: argparse.Namespace) -> int:
    """Run the trial the options describe: a summary on stdout, --figures and --json if asked."""
    from cogait.devices.skywalker.metrics import pulse_order, recovery_from_undisturbed, trial_metrics
    from cogait.devices.skywalker.simulate import simulate
    from cogait.provenance import stamp

    config = build_config(args)
    if args.dump_config:
        print(dump_toml(to_mapping(config), "cogait scenario, resolved: every field in force (cogait skywalker "
                                            "simulate --config FILE)"))
        return 0
    check_output_paths(args.json, args.figures)
    output = JsonOutput(args.json)
    legs = [simulate(config)]
    if config.legs == 2:  # the other side: independent under a fixed hip, its own marker noise
        legs.append(simulate(dataclasses.replace(config, seed=config.seed + 1)))
    metrics = [trial_metrics(run) for run in legs]
    payload = dict(metrics[0])
    if config.disturbances:  # each pulse's own effect, the gait's transients apart: against the trial without it
        recoveries: list = [None] * len(config.disturbances)
        order = pulse_order(legs[0])
        for rank, index in enumerate(order):
            earlier = tuple(config.disturbances[i] for i in order[:rank])
            twin = simulate(dataclasses.replace(config, disturbances=earlier, legs=1))
            recoveries[index] = recovery_from_undisturbed(legs[0], twin, index)
        payload["recoveries_from_undisturbed_s"] = recoveries
        payload["recovery_from_undisturbed_s"] = None if None in recoveries else max(recoveries)
    if config.tracked:  # the same trial on the idealised 1 kHz marker, every metric beside the tracked one's
        idealised = trial_metrics(simulate(dataclasses.replace(config, tracked=False)))
        payload["idealised_marker"] = {k: v for k, v in idealised.items() if k != "events"}
        ours, theirs = metrics[0]["stance_rms_error_m"], idealised["stance_rms_error_m"]
        payload["tracked_over_idealised_stance_rms"] = ours / theirs if ours is not None and theirs else None
    if config.legs == 2:
        # the left side walks the same trial half a stride behind: its times on the right's clock
        offset = 0.5 * _mean_stride_s(legs[0])
        payload["legs"] = [{"side": side, "time_offset_s": shift, **m, "events": _shifted(m["events"], shift)}
                           for side, shift, m in zip(("right", "left"), (0.0, offset), metrics, strict=True)]
    for line in summary(payload):
        output.show(line)
    if not legs[0].completed:
        note(f"stride {metrics[0]['strides'] + 1} did not end in a heel strike within the stride limit: the trial "
             "stopped there")
    if args.figures is not None:
        from cogait.devices.skywalker.fig9 import write_fig9
        from cogait.devices.skywalker.figures import trial_figures

        for path in [*trial_figures(legs[0], args.figures), write_fig9(config, args.figures)]:
            output.show(f"wrote {path}")
    output.write({**stamp(to_mapping(config)), **payload})
    return 0


def _mean_stride_s(run) -> float:
    """The trial's mean stride [s] (its planned stance and swing if it walked less than two strides)."""
    if len(run.stride_starts) >= 2:
        return float(np.mean(np.diff(run.stride_starts)))
    return run.config.planned_stride_s


def _shifted(events: list[dict], by_s: float) -> list[dict]:
    """Per-stride events with every time [s] moved by ``by_s``."""
    return [{k: (v + by_s if k == "start_s" else [x + by_s for x in v] if isinstance(v, list) else v)
             for k, v in stride.items()} for stride in events]


def _mm(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{1e3 * x:.2f} mm"


def summary(m: dict) -> list[str]:
    """A few lines for people: the tracking, the recovery, the forces, the timing."""
    recovery = "none" if m["recovery_s"] is None else f"{m['recovery_s']:.3f} s"
    if "recovery_from_undisturbed_s" in m:
        own = m["recovery_from_undisturbed_s"]
        recovery += f" (from the undisturbed trial: {'none' if own is None else f'{own:.3f} s'})"
    return [f"Skywalker: {m['strides']} stride(s) completed, {m['simulated_s']:.2f} s simulated in "
            f"{m['wall_s']:.3f} s (compile {m['compile_s']:.2f} s)",
            f"stance error from stride {m['errors_from_stride']}: RMS {_mm(m['stance_rms_error_m'])}, max "
            f"{_mm(m['stance_max_error_m'])}; recovery {recovery}",
            f"heel-strike peak force {m['heel_strike_peak_force_n'] or float('nan'):.0f} N; least normal force asked "
            f"{m['min_commanded_normal_force_n'] or float('nan'):.0f} N; swing clearance "
            f"{_mm(m['min_swing_clearance_m'])}",
            f"the heel the controller saw: RMS {_mm(m['heel_seen_rms_error_m'])} from the true one "
            f"({'camera and encoders' if m['tracked'] else 'idealised 1 kHz marker'})"]
