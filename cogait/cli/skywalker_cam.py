"""``cogait skywalker cam``: design the MIT-Skywalker's cam (seed 002, Table 1, Fig. 4) and report its margins.

    cogait skywalker cam --json cam.json                     Table 1's cam
    cogait skywalker cam --stroke-m 0.12 --min-radius-m 0.11 --swing-s 0.8 --figures out/

prints a short summary; ``--json`` writes the checks and margins (cogait_version, git_commit and config first) and
``--figures DIR`` a Fig. 4-like PNG.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cogait.cli.parsing import JsonOutput, check_output_paths, finite_float
from cogait.errors import ConfigError

#: CamDesign field -> the option a user typed, for error messages.
_OPTION_OF_FIELD = {"stroke_m": "--stroke-m", "min_radius_m": "--min-radius-m", "swing_s": "--swing-s"}


def register(verbs) -> None:
    """Adds the ``cam`` verb to ``cogait skywalker``."""
    p = verbs.add_parser("cam", help="design the cam that lowers a treadmill (Table 1, Fig. 4) and check it",
                         description="Design the Skywalker's 3-lobe cam from two cubic flanks (Table 1 by default), "
                                     "check it against the spec and report the time margin, pressure angle, "
                                     "follower motion and the torque of eq. (18) at two walking speeds.")
    p.add_argument("--stroke-m", type=finite_float("--stroke-m", "m"), default=None, metavar="M",
                   help="treadmill clearance (the cam's stroke) in m (default: Table 1's 0.09)")
    p.add_argument("--min-radius-m", type=finite_float("--min-radius-m", "m"), default=None, metavar="M",
                   help="the cam's minimum radius in m, where the treadmill is lowered (default: Table 1's 0.063)")
    p.add_argument("--swing-s", type=finite_float("--swing-s", "s"), default=None, metavar="S",
                   help="swing duration the lowering and raising must fit in, in s (default: Table 1's 0.8)")
    p.add_argument("--json", type=Path, default=None, metavar="PATH",
                   help="write the checks and margins as JSON, with cogait's version, the git commit and the "
                        "design ('-': to standard output, the summary then on stderr)")
    p.add_argument("--figures", type=Path, default=None, metavar="DIR", help="write the cam figure (PNG) into DIR")
    p.set_defaults(handler=run_cam)


def build_design(args: argparse.Namespace):
    """The CamDesign the options describe (Table 1 for those left out); ConfigError names the option at fault."""
    from cogait.devices.skywalker.cam import CamDesign

    given = {field: getattr(args, field) for field in _OPTION_OF_FIELD if getattr(args, field, None) is not None}
    try:
        return CamDesign(**given)
    except ConfigError as e:
        option = _OPTION_OF_FIELD.get(e.field)
        if option is None:
            raise
        raise ConfigError(option, getattr(args, e.field), e.allowed, e.unit) from None


def _yes(flag: bool) -> str:
    return "yes" if flag else "NO"


def format_summary(report: dict) -> str:
    """A few lines for people: the spec's checks, the margins at full speed and per walking speed."""
    full = report["at_full_speed"]
    checks = report["checks"]
    lines = [
        f"Skywalker cam: {report['lobes']} lobes, clearance {report['clearance_m'] * 1e3:.1f} mm, radius "
        f"{report['min_radius_m'] * 1e3:.1f}-{report['max_radius_m'] * 1e3:.1f} mm, flanks "
        f"{report['flank_angle_deg']:.1f} deg each, stance dwell {report['raised_dwell_deg']:.1f} deg",
        f"meets spec: {_yes(report['meets_spec'])} (clearance {_yes(checks['clearance_ok'])}, min radius "
        f"{_yes(checks['min_radius_ok'])}, C1 {_yes(checks['c1_continuous'])}, fits the {report['swing_s']:g} s "
        f"swing {_yes(checks['fits_swing'])})",
        f"time margin {report['time_margin_s']:+.3f} s (needs {report['time_needed_s']:.3f} s at "
        f"{full['cam_speed_rad_s']:g} rad/s); max pressure angle {report['max_pressure_angle_deg']:.1f} deg",
        f"at full speed: follower {full['follower_velocity_peak_m_s']:.3f} m/s, "
        f"{full['follower_acceleration_peak_m_s2']:.2f} m/s^2; cam torque {full['cam_torque_peak_nm']:.1f} N·m, "
        f"motor {full['motor_torque_peak_nm']:.2f} N·m; lift force >= {full['lift_force_min_n']:.0f} N",
    ]
    for row in report["walking_speeds"]:
        need = row["at_needed_speed"]
        lines.append(
            f"  {row['walking_speed_m_s']:.2f} m/s ({row['walking_speed_mph']:.1f} mph): normative swing "
            f"{row['normative_swing_s']:.2f} s, margin {row['time_margin_s']:+.2f} s; the swing needs the motor at "
            f"{need['motor_speed_rad_s']:.1f} rad/s ({'ok' if row['fits_at_max_speed'] else 'over its max'}), "
            f"cam torque {need['cam_torque_peak_nm']:.1f} N·m"
            + ("" if need["contact_kept"] else ", the treadmill leaves the cam"))
    return "\n".join(lines)


def run_cam(args: argparse.Namespace) -> int:
    """Validate the design and the outputs (errors before any work), check the design, print, then write the figure
    and the JSON."""
    from cogait.devices.skywalker.cam_check import cam_report
    from cogait.provenance import stamp

    design = build_design(args)
    check_output_paths(args.json, args.figures)
    report = cam_report(design)
    output = JsonOutput(args.json)
    output.show(format_summary(report))
    if args.figures is not None:
        from cogait.devices.skywalker.cam_figure import cam_figure

        for path in cam_figure(design, args.figures):
            output.show(f"wrote {path}")
    output.write(stamp(design.to_mapping()) | report)
    return 0

