"""The MIT-Skywalker's cam (seed 002, Table 1, Fig. 4, eqs. 16-18): profile, spec checks, margins and the CLI."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

import cogait.data
from cogait.cli.main import main
from cogait.devices.skywalker import cam
from cogait.devices.skywalker.cam import CamDesign
from cogait.devices.skywalker.cam_check import (
    check_spec,
    continuity,
    flank_for_pressure_angle,
    min_radius_for_pressure_angle,
    normative_swing,
    peaks,
    time_margin_s,
)
from cogait.errors import ConfigError
from cogait.units import GRAVITY_M_S2

TABLE1 = CamDesign()
# a second design: other stroke and radius, explicit flanks and a lowered dwell
OTHER = CamDesign(stroke_m=0.12, min_radius_m=0.11, flank_angle_rad=0.6, lowered_dwell_rad=0.1)
DESIGNS = pytest.mark.parametrize("design", [TABLE1, OTHER], ids=["table1", "other"])


def _away_from_junctions(design: CamDesign, theta: np.ndarray, gap: float = 1e-3) -> np.ndarray:
    """The mask of cam angles more than ``gap`` (rad) from any junction, 2 pi included."""
    phase = np.mod(theta, design.lobe_rad)
    ends = np.append(design.junctions_rad()[: len(design.junctions_rad()) // design.lobes], design.lobe_rad)
    return np.min(np.abs(phase[:, None] - ends[None, :]), axis=1) > gap


def _flank_points(design: CamDesign, n: int = 400) -> np.ndarray:
    """Cam angles strictly inside the flanks of every lobe (rad)."""
    b, d = design.flank_rad, design.lowered_dwell_rad
    u = np.linspace(0.01, 0.99, n)
    one = np.concatenate([u * b, b + d + u * b])
    return (np.arange(design.lobes)[:, None] * design.lobe_rad + one[None, :]).ravel()


@DESIGNS
def test_slope_and_curvature_match_finite_differences(design):
    """df/dtheta and d2f/dtheta2 equal central differences of f and of df/dtheta inside the flanks and dwells."""
    theta = np.linspace(0.0, 2.0 * math.pi, 5001)
    theta = theta[_away_from_junctions(design, theta)]
    h = 1e-6
    fd1 = (cam.f(design, theta + h) - cam.f(design, theta - h)) / (2 * h)
    fd2 = (cam.df_dtheta(design, theta + h) - cam.df_dtheta(design, theta - h)) / (2 * h)
    np.testing.assert_allclose(cam.df_dtheta(design, theta), fd1, atol=1e-8)
    np.testing.assert_allclose(cam.d2f_dtheta2(design, theta), fd2, atol=1e-6)


@DESIGNS
def test_position_and_velocity_are_continuous_at_every_junction(design):
    """At each junction f and the one-sided difference slopes agree from left and right (C^1); f'' may jump."""
    h = 1e-6
    at = design.junctions_rad()
    assert len(at) == design.lobes * (4 if design.lowered_dwell_rad > 0 else 3)
    left_f, right_f = cam.f(design, at - 1e-12), cam.f(design, at)
    left_slope = (cam.f(design, at) - cam.f(design, at - h)) / h
    right_slope = (cam.f(design, at + h) - cam.f(design, at)) / h
    np.testing.assert_allclose(left_f, right_f, atol=1e-12)
    # a one-sided difference is off by up to h |f''| / 2 (f'' at most 6 s / b^2), plus the junction's own rounding
    np.testing.assert_allclose(left_slope, right_slope, atol=h * 6.0 * design.stroke_m / design.flank_rad ** 2 + 1e-9)
    jumps = continuity(design)
    assert jumps["c1_continuous"]
    # the cubic's acceleration jumps by 6 s / b^2 where a flank meets a dwell: the check sees that it is only C^1
    assert jumps["curvature_jump_max_m_per_rad2"] == pytest.approx(6.0 * design.stroke_m / design.flank_rad ** 2,
                                                                  rel=1e-6)


@DESIGNS
def test_the_lobe_repeats_around_the_cam(design):
    """f(theta + 2 pi / lobes) = f(theta), and df/dtheta likewise, for any theta."""
    theta = np.random.default_rng(0).uniform(-10.0, 10.0, 2000)
    step = 2.0 * math.pi / design.lobes
    np.testing.assert_allclose(cam.f(design, theta + step), cam.f(design, theta), atol=1e-12)
    np.testing.assert_allclose(cam.df_dtheta(design, theta + step), cam.df_dtheta(design, theta), atol=1e-9)


@DESIGNS
def test_clearance_and_minimum_radius_are_as_specified(design):
    """Over a dense sampling the drop spans [0, stroke] and the radius [r_min, r_min + stroke]."""
    theta = np.linspace(0.0, 2.0 * math.pi, 200001)
    y, r = cam.f(design, theta), cam.radius(design, theta)
    assert y.min() == pytest.approx(0.0, abs=1e-15)
    assert y.max() == pytest.approx(design.stroke_m, rel=1e-8)
    assert r.min() == pytest.approx(design.min_radius_m, rel=1e-8)
    assert r.max() == pytest.approx(design.min_radius_m + design.stroke_m, rel=1e-12)
    checks = check_spec(design)
    assert checks["clearance_ok"] and checks["min_radius_ok"]


def test_table1_allotment_fills_the_swing_at_full_cam_speed():
    """Table 1: 40 rad/s through 20:1 is 2 rad/s, so the 0.8 s swing is 1.6 rad: two 0.8 rad flanks, margin 0."""
    assert TABLE1.cam_speed_rad_s == pytest.approx(2.0)
    assert TABLE1.flank_rad == pytest.approx(0.8)
    assert TABLE1.raised_dwell_rad == pytest.approx(2.0 * math.pi / 3.0 - 1.6)
    assert time_margin_s(TABLE1) == pytest.approx(0.0, abs=1e-12)
    assert check_spec(TABLE1)["meets_spec"]


def test_a_swing_too_short_for_gravity_does_not_meet_the_spec():
    """A 0.01 s swing fits the flanks into the time at full speed, but the lowering then needs more than g
    downward: the treadmill, resting on the cam, would leave it, so the design does not meet the spec (Table 1's
    does, 3.4 m/s^2 at full speed)."""
    short = CamDesign(swing_s=0.01)
    checks = check_spec(short)
    assert checks["fits_swing"] and not checks["follower_kept"] and not checks["meets_spec"]
    assert check_spec(TABLE1)["follower_kept"]


def test_time_margin_matches_its_closed_form():
    """time margin = swing_s - (2 b + d) / (motor_speed / gear_ratio), for explicit flanks and a lowered dwell."""
    design = CamDesign(flank_angle_rad=0.55, lowered_dwell_rad=0.2, motor_speed_rad_s=30.0, gear_ratio=12.0)
    assert time_margin_s(design) == pytest.approx(0.8 - (2 * 0.55 + 0.2) / (30.0 / 12.0), rel=1e-12)
    late = CamDesign(flank_angle_rad=0.9)
    assert time_margin_s(late) == pytest.approx(0.8 - 1.8 / 2.0)
    assert not check_spec(late)["fits_swing"] and not check_spec(late)["meets_spec"]


@DESIGNS
def test_pressure_angle_matches_the_profile_geometry(design):
    """atan((dr/dtheta)/r) equals the angle between the Cartesian profile's normal (numerically differentiated)
    and the radial line of the follower, and its maximum is the refined flank maximum."""
    theta = np.linspace(0.0, 2.0 * math.pi, 100001)
    x, y = cam.profile_xy(design, theta)
    tx, ty = np.gradient(x, theta), np.gradient(y, theta)
    radial = np.stack([np.cos(theta), np.sin(theta)])
    normal = np.stack([ty, -tx])  # the tangent turned a right angle
    cos_angle = np.abs(radial[0] * normal[0] + radial[1] * normal[1]) / np.hypot(*normal)
    geometric = np.arccos(np.clip(cos_angle, 0.0, 1.0))
    inside = _away_from_junctions(design, theta)
    np.testing.assert_allclose(np.abs(cam.pressure_angle(design, theta))[inside], geometric[inside], atol=1e-6)
    assert cam.max_pressure_angle(design) == pytest.approx(geometric.max(), abs=1e-6)


def test_larger_radius_lowers_and_larger_stroke_raises_the_pressure_angle():
    """At fixed flanks the pressure angle falls with r_min and rises with the stroke; the limit solvers invert it."""
    angles = [cam.flank_pressure_angle_max(0.09, r, 0.8) for r in (0.063, 0.08, 0.11, 0.15)]
    assert all(a > b for a, b in zip(angles, angles[1:], strict=False))
    assert cam.flank_pressure_angle_max(0.12, 0.063, 0.8) > angles[0]
    limit = math.radians(45.0)
    r45 = min_radius_for_pressure_angle(0.09, 0.8, limit)
    assert cam.flank_pressure_angle_max(0.09, r45, 0.8) == pytest.approx(limit, abs=1e-9)
    b45 = flank_for_pressure_angle(0.09, 0.063, limit)
    assert cam.flank_pressure_angle_max(0.09, 0.063, b45) == pytest.approx(limit, abs=1e-9)


@DESIGNS
def test_eq18_torque_is_virtual_work(design):
    """tau = F_y df/dtheta (eq. 18): tau dtheta = F_y dy locally, and over a raising flank the cam's work is m g s
    (the treadmill starts and ends at rest)."""
    omega = design.cam_speed_rad_s
    theta = _flank_points(design)
    h = 1e-6
    dy = cam.f(design, theta + h) - cam.f(design, theta - h)
    force_y = -cam.lift_force(design, theta, omega)  # the cam's force on the treadmill along the seed's y (down)
    np.testing.assert_allclose(cam.cam_torque(design, theta, omega) * 2 * h, force_y * dy, rtol=1e-6, atol=1e-12)
    start = design.flank_rad + design.lowered_dwell_rad
    raising = np.linspace(start, start + design.flank_rad, 20001)
    work = np.trapezoid(cam.cam_torque(design, raising, omega), raising)
    assert work == pytest.approx(design.treadmill_mass_kg * GRAVITY_M_S2 * design.stroke_m, rel=1e-6)
    np.testing.assert_allclose(cam.motor_torque(design, theta, omega) * design.gear_ratio,
                               cam.cam_torque(design, theta, omega), rtol=1e-12)


def test_on_the_dwells_the_cam_needs_no_torque_for_any_force():
    """df/dtheta = 0 on both dwells, so eq. (18) gives tau = 0 whatever the treadmill weighs."""
    b, d = OTHER.flank_rad, OTHER.lowered_dwell_rad
    dwells = np.concatenate([np.linspace(b + 1e-6, b + d - 1e-6, 50),
                             np.linspace(2 * b + d + 1e-6, OTHER.lobe_rad - 1e-6, 50)])
    for mass in (1.0, 40.0, 500.0):
        assert np.all(cam.cam_torque(OTHER, dwells, 2.0, mass) == 0.0)
    assert "structure" in cam.DWELL_LOAD_PATH


@DESIGNS
def test_peak_follower_motion_matches_the_sampled_profile(design):
    """The closed-form peaks 1.5 s omega / b and 6 s omega^2 / b^2 equal the maxima of the sampled motion."""
    omega = 1.7
    theta = np.linspace(0.0, design.lobe_rad, 200001)
    got = peaks(design, omega)
    v = np.abs(cam.follower_velocity(design, theta, omega)).max()
    a = np.abs(cam.follower_acceleration(design, theta, omega)).max()
    assert got["follower_velocity_peak_m_s"] == pytest.approx(v, rel=1e-6)
    assert got["follower_acceleration_peak_m_s2"] == pytest.approx(a, rel=1e-9)
    assert got["lift_force_min_n"] == pytest.approx(design.treadmill_mass_kg * (GRAVITY_M_S2 - a), rel=1e-9)


# Schwartz et al. (2008) mean dimensionless step length per speed class (the 'ANOVA' sheet), not used by the code
_SCHWARTZ_STEP_LENGTH = (0.5098936239918928, 0.6399543778160236, 0.7596025642353421, 0.849746263630137,
                         0.9219590919701213)


def test_normative_cadence_is_in_steps_consistent_with_step_length():
    """At each of Schwartz's speed classes, speed / step frequency is the published step length (Hof scaling)."""
    from cogait.devices.skywalker.cam_check import _schwartz

    leg = 0.92
    for hof_speed, step_length in zip(_schwartz()[0], _SCHWARTZ_STEP_LENGTH, strict=True):
        speed = hof_speed * math.sqrt(GRAVITY_M_S2 * leg)
        swing = normative_swing(speed, leg)
        step_m = speed * swing["stride_s"] / 2.0
        assert step_m / leg == pytest.approx(step_length, rel=0.01)
        assert not swing["extrapolated"]


_CSV = Path(cogait.data.__file__).parent / "schwartz2008_children_speed_classes_summary.csv"


def test_normative_swing_follows_the_schwartz_csv():
    """At each speed class the swing is (1 - foot-off) x 2 / cadence of the shipped CSV (read here with csv, not
    the module's loader), Hof-scaled."""
    rows = [r for r in csv.reader(line for line in _CSV.open() if not line.startswith("#"))][1:]
    table = {(r[0].strip(), r[1]): float(r[3]) for r in rows}
    leg = 0.92
    for cls in ("Very Slow", "Slow", "Free", "Fast", "Very Fast"):
        speed = table["Dimensionless Speed", cls] * math.sqrt(GRAVITY_M_S2 * leg)
        expected = ((1.0 - table["Ipsilateral Foot Off  [% cycle]", cls]) * 2.0
                    / (table["Dimensionless Cadence", cls] * math.sqrt(GRAVITY_M_S2 / leg)))
        assert normative_swing(speed, leg)["swing_s"] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize(("fields", "field"), [
    ({"stroke_m": -0.01}, "stroke_m"), ({"min_radius_m": 0.0}, "min_radius_m"), ({"swing_s": math.nan}, "swing_s"),
    ({"lobes": 0}, "lobes"), ({"flank_angle_rad": 1.5}, "flank_angle_rad"),
    ({"lowered_dwell_rad": 2.0}, "lowered_dwell_rad"), ({"walking_speeds_m_s": ()}, "walking_speeds_m_s"),
])
def test_impossible_designs_are_refused_naming_the_field(fields, field):
    """A CamDesign outside its ranges (or whose flanks do not fit the lobe) raises ConfigError naming the field."""
    with pytest.raises(ConfigError) as err:
        CamDesign(**fields)
    assert err.value.field == field and err.value.allowed


def test_cli_writes_the_contracted_json(tmp_path, capsys):
    """``cogait skywalker cam --json`` writes Table 1's design with the contracted keys and the provenance stamp."""
    out = tmp_path / "cam.json"
    assert main(["skywalker", "cam", "--json", str(out), "--figures", str(tmp_path / "fig")]) == 0
    data = json.loads(out.read_text())
    for key in ("clearance_m", "min_radius_m", "lobes", "meets_spec", "time_margin_s", "max_pressure_angle_deg",
                "cogait_version", "git_commit", "config", "walking_speeds", "dwell_load_path", "tradeoffs"):
        assert key in data
    assert data["clearance_m"] == pytest.approx(0.09) and data["min_radius_m"] == pytest.approx(0.063)
    assert data["lobes"] == 3 and data["meets_spec"] is True
    assert data["config"]["stroke_m"] == 0.09 and len(data["walking_speeds"]) == 2
    assert (tmp_path / "fig" / "skywalker_cam.png").stat().st_size > 10_000
    assert "meets spec: yes" in capsys.readouterr().out


def test_cli_designs_another_cam(tmp_path):
    """--stroke-m, --min-radius-m and --swing-s reach the design and its JSON."""
    out = tmp_path / "cam.json"
    assert main(["skywalker", "cam", "--stroke-m", "0.12", "--min-radius-m", "0.11", "--swing-s", "1.0",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["clearance_m"] == pytest.approx(0.12) and data["min_radius_m"] == pytest.approx(0.11)
    assert data["config"]["swing_s"] == 1.0


@pytest.mark.parametrize(("argv", "option"), [
    (["--stroke-m", "-1"], "--stroke-m"), (["--min-radius-m", "0.001"], "--min-radius-m"),
    (["--swing-s", "0"], "--swing-s"), (["--stroke-m", "nan"], "--stroke-m"),
])
def test_cli_bad_input_exits_2_and_writes_nothing(argv, option, tmp_path, capsys):
    """Bad input: one stderr line naming the option, the value and the allowed range with unit; exit 2; no files."""
    out, figures = tmp_path / "cam.json", tmp_path / "fig"
    assert main(["skywalker", "cam", *argv, "--json", str(out), "--figures", str(figures)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"cogait: error: {option}: got ") and "allowed:" in err[0]
    assert "[" in err[0].split("allowed:")[1]  # the unit
    assert not out.exists() and not figures.exists()
