"""The exoskeleton's walking pattern (cogait.devices.exoskeleton.pattern, zmp): eqs. (1)-(5)'s constraint points,
the feet's rolls without slip, the hip's continuity across steps, eq. (8)'s H_hmax as read, the legs' inverse
kinematics, and the ZMP against closed forms."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cogait.devices.exoskeleton.body import table1_biped
from cogait.devices.exoskeleton.pattern import PatternShape, hip_height_max, plan_step, step_pose
from cogait.devices.exoskeleton.zmp import criterion, link_states, zmp_x
from cogait.errors import ConfigError
from cogait.units import GRAVITY_M_S2

DS, TC = 0.5, 0.9


@pytest.fixture(scope="module")
def biped():
    return table1_biped()


@pytest.fixture(scope="module")
def step(biped):
    return plan_step(DS, TC, 0.22, 0.14, biped)


def test_the_foot_path_meets_every_point_of_eqs_1_to_3(step, biped):
    """At 0, T_d, T_m, T_c and T_c + T_d the swing ankle is at eq. (2)'s x and eq. (3)'s z, the sole at eq. (1)'s
    angle (0, -q_b, -, +q_f, 0 in this module's counter-clockwise sign), with l_af the ankle-to-toe distance."""
    shape, f = PatternShape(), biped.foot
    l_an, l_ab, l_af = f.ankle_height_m, f.heel_behind_ankle_m, f.length_m - f.heel_behind_ankle_m
    qb, qf = shape.lift_off_rad, shape.landing_rad
    td, tm = shape.double_support_share * TC, shape.peak_time_share * TC
    expected = [(0.0, 0.0, l_an, 0.0), (td, l_an * math.sin(qb) + l_af * (1 - math.cos(qb)),
                                       l_af * math.sin(qb) + l_an * math.cos(qb), -qb),
                (tm, shape.peak_ahead_share * DS, shape.peak_height_share * DS + l_an, None),
                (TC, 2 * DS - l_an * math.sin(qf) - l_ab * (1 - math.cos(qf)),
                 l_ab * math.sin(qf) + l_an * math.cos(qf), qf), (TC + td, 2 * DS, l_an, 0.0)]
    for t, x, z, angle in expected:
        got = [float(v[0]) for v in step.foot(np.array([t]))]
        assert got[:2] == pytest.approx([x, z], abs=1e-12)
        if angle is not None:
            assert got[2] == pytest.approx(angle, abs=1e-12)


def test_the_rolling_foot_neither_slips_nor_sinks(step, biped):
    """While the foot rolls onto its toe (0 to T_d) the toe stays where it was, on the ground; while it lands
    (T_c to T_c + T_d) the heel does, to 1e-12 m."""
    f = biped.foot
    td = step.double_support_s
    for span, forward in ((np.linspace(0, td, 50), f.length_m - f.heel_behind_ankle_m),
                          (np.linspace(TC, TC + td, 50), -f.heel_behind_ankle_m)):
        x, z, angle = step.foot(span)
        px = x + np.cos(angle) * forward + np.sin(angle) * f.ankle_height_m
        pz = z + np.sin(angle) * forward - np.cos(angle) * f.ankle_height_m
        np.testing.assert_allclose(pz, 0.0, atol=1e-12)
        np.testing.assert_allclose(px, px[0], atol=1e-12)


def test_the_hip_meets_eq5_and_runs_on_smoothly_across_steps(step):
    """x_h is x_ed ahead of the rear ankle at 0, x_sd behind the front one at T_d and D_s further on at T_c, and
    its velocity and acceleration at T_c equal the next step's at 0 (the same step shifted by D_s); z_h (eq. 4)
    is H_hmin at T_d / 2 and H_hmax at mid single support, periodic."""
    td = step.double_support_s
    assert step.hip_x(np.array([0.0, td, TC])) == pytest.approx([0.22, DS - 0.14, DS + 0.22], abs=1e-12)
    for nu in (1, 2):
        assert float(step.hip_x(np.array([TC]), nu)[0]) == pytest.approx(float(step.hip_x(np.array([0.0]), nu)[0]),
                                                                          abs=1e-9)
    t = np.linspace(0, TC, 9001)
    z = step.hip_z(t)
    assert t[np.argmin(z)] == pytest.approx(td / 2, abs=2e-4) and z.min() == pytest.approx(step.hip_min_m)
    assert t[np.argmax(z)] == pytest.approx((TC + td) / 2, abs=2e-4) and z.max() == pytest.approx(step.hip_max_m)


def test_eq4_as_printed_puts_its_knot_at_half_of_tc_minus_td_and_overshoots(biped):
    """peak_as_printed: z_h = H_hmax at 0.5 (T_c - T_d); the knots are then uneven in the period, and the spline
    rises above H_hmax between them (it is not the highest point, one reason the default reads mid single
    support, where the periodic spline's top is the knot)."""
    printed = plan_step(DS, TC, 0.22, 0.14, biped, PatternShape(peak_as_printed=True))
    knot = 0.5 * (TC - 0.2 * TC)
    assert float(printed.hip_z(np.array([knot]))[0]) == pytest.approx(printed.hip_max_m, abs=1e-12)
    assert printed.hip_z(np.linspace(0, TC, 9001)).max() > printed.hip_max_m + 1e-3


def test_h_hmax_is_the_triangle_height_scaled_by_the_absolute_alphas(biped):
    """Eq. (8) with |alpha_1| |alpha_2|: at the nominal gait the isosceles triangle's height plus the ankle's;
    above D_s = 0.5 the printed product (1 - x^2)(1 - y^3.2) (both alphas negative); below it (1 - y^3.2), positive
    where the printed alpha_1 = 1 would make it negative."""
    legs, ankle = biped.thigh.length_m + biped.shank.length_m, biped.foot.ankle_height_m
    assert hip_height_max(0.5, 0.9, biped) == pytest.approx(math.sqrt(legs ** 2 - 0.0625) + ankle)
    base = math.sqrt(legs ** 2 - 0.3 ** 2) + ankle
    alpha1, alpha2 = ((0.6 - 0.5) / 0.5) ** 2 - 1, (0.1 / 0.9) ** 3.2 - 1
    assert hip_height_max(0.6, 1.0, biped) == pytest.approx(base * alpha1 * alpha2)
    low = hip_height_max(0.45, 0.8, biped)
    assert low > 0.0 and low == pytest.approx((math.sqrt(legs ** 2 - 0.225 ** 2) + ankle) * (1 - (0.1 / 0.9) ** 3.2))


def test_the_legs_inverse_kinematics_keeps_the_links_lengths_and_the_knee_forward(step, biped):
    """Hip to knee is the thigh's length and knee to ankle the shank's at every reachable sample, the knee in
    front of the hip-ankle line (bent the human way)."""
    pose = step_pose(step, biped, np.linspace(0, TC, 91)[:-1])
    assert pose.reachable.all()
    for leg in range(2):
        np.testing.assert_allclose(np.hypot(*(pose.knees[:, leg] - pose.hip).T), biped.thigh.length_m, atol=1e-12)
        np.testing.assert_allclose(np.hypot(*(pose.ankles[:, leg] - pose.knees[:, leg]).T), biped.shank.length_m,
                                   atol=1e-12)
        d, k = pose.ankles[:, leg] - pose.hip, pose.knees[:, leg] - pose.hip
        assert np.all(d[:, 0] * k[:, 1] - d[:, 1] * k[:, 0] >= -1e-12)


def test_the_zmp_of_a_still_pose_is_the_centre_of_mass_and_of_a_sliding_one_the_cart_tables(step, biped):
    """Held still, the ZMP is under the centre of mass; slid forward at a constant acceleration a without turning,
    it is x_com - z_com a / g (the cart-table model's closed form), to 1e-9 m."""
    pose = step_pose(step, biped, np.full(20, 0.4))
    masses, _, centres, _ = link_states(pose, biped)
    com = (masses[None, :, None] * centres).sum(axis=1) / masses.sum()
    np.testing.assert_allclose(zmp_x(pose, biped, 0.01), com[:, 0], atol=1e-9)
    t = np.arange(20) * 0.01
    a = 2.0
    shift = 0.5 * a * t ** 2
    moved = dataclasses.replace(pose, hip=pose.hip + np.c_[shift, 0 * shift],
                                ankles=pose.ankles + np.stack([np.c_[shift, 0 * shift]] * 2, axis=1),
                                knees=pose.knees + np.stack([np.c_[shift, 0 * shift]] * 2, axis=1))
    np.testing.assert_allclose(zmp_x(moved, biped, 0.01), com[:, 0] + shift - com[:, 1] * a / GRAVITY_M_S2, atol=1e-9)


@pytest.mark.parametrize("ds, tc", [(0.5, 0.9), (0.58, 0.8)])
def test_the_step_family_is_each_steps_own_pattern(biped, ds, tc):
    """A StepFamily's pose at (x_ed, x_sd), the hip's x linear in them, is plan_step's own at that point (1e-12 m),
    and its J is the one from that pose's trace, feasible or not alike, over a grid of the box."""
    from cogait.devices.exoskeleton.zmp import StepFamily, trace

    family = StepFamily(ds, tc, biped)
    for x_ed in np.linspace(0.02, 0.5 * ds - 0.02, 5):
        for x_sd in np.linspace(0.02, 0.5 * ds - 0.02, 5):
            own = step_pose(plan_step(ds, tc, x_ed, x_sd, biped), biped, family.pose.t)
            fast = family.pose_at(x_ed, x_sd)
            np.testing.assert_allclose(fast.hip, own.hip, atol=1e-12)
            np.testing.assert_allclose(fast.knees, own.knees, atol=1e-12)
            assert np.array_equal(fast.reachable, own.reachable)
            got = family.criterion(x_ed, x_sd)
            assert got.feasible == bool(own.reachable.all())
            if got.feasible:
                z = trace(own, biped, family.dt)
                assert got.J == pytest.approx(float(np.mean(z.distance ** 2)), rel=1e-12)


def test_the_empirical_hip_height_keeps_the_domain_where_a_fixed_one_loses_it(biped):
    """The seed's Figs. 4-5: with H_hmax held at the nominal gait's, a longer step (D_s 0.6 m) leaves a pattern for
    under 40 % of the box that D_s 0.5 m has; with eqs. (8)-(10) it keeps at least 80 % of it; T_c does not
    change the domain (0.8 against 1.0 s, either way)."""
    from cogait.devices.exoskeleton.pattern_figures import surface

    def share(ds, tc, rule):
        _, j = surface(ds, tc, biped, PatternShape(hip_height=rule), grid=16)
        return np.mean(np.isfinite(j))

    for rule in ("nominal", "empirical"):
        assert share(0.5, 0.8, rule) == pytest.approx(share(0.5, 1.0, rule), abs=0.02)
    assert share(0.6, 0.9, "nominal") < 0.4 * share(0.5, 0.9, "nominal")
    assert share(0.6, 0.9, "empirical") >= 0.8 * share(0.5, 0.9, "empirical")


def test_the_inverse_kinematics_domain_is_a_fraction_of_the_box(biped):
    """At the nominal D_s = 0.5, T_c = 0.9, a pattern exists for 20-40 % of (x_ed, x_sd) in (0, 0.5 D_s)^2 (the
    issue's independent study: 20-30 %), and J is smallest inside it."""
    grid = np.linspace(0.01, 0.24, 12)
    found = [criterion(DS, TC, xe, xs, biped) for xe in grid for xs in grid]
    share = np.mean([c.feasible for c in found])
    assert 0.2 <= share <= 0.4
    assert min(c.J for c in found if c.feasible) > 0.0


def test_a_bad_shape_is_refused_with_its_field():
    """A double support over half a step (0.49 with eq. 4's printed peak), or a peak before lift-off: ConfigError."""
    with pytest.raises(ConfigError, match="double_support_share"):
        PatternShape(double_support_share=0.6)
    with pytest.raises(ConfigError, match="double_support_share"):
        PatternShape(double_support_share=0.5, peak_time_share=0.7, peak_as_printed=True)
    PatternShape(double_support_share=0.5, peak_time_share=0.7)
    with pytest.raises(ConfigError, match="peak_time_share"):
        PatternShape(peak_time_share=0.1)


@pytest.fixture(scope="module")
def searches(biped):
    from cogait.devices.exoskeleton.pattern_search import search

    return {start: search(DS, TC, biped, start, rate=10.0) for start in ((0.15, 0.2), (0.05, 0.05), (0.24, 0.1))}


def test_the_default_descent_reaches_one_optimum_from_any_start_downhill(searches, biped):
    """From three starts, one outside the domain, the default descent ends within 1 mm of the same (x_ed, x_sd),
    every iterate has a pattern, J never rises along the way, and the end is no worse than a 12 x 12 grid's best."""
    ends = np.array([[r.x_ed, r.x_sd] for r in searches.values()])
    assert np.ptp(ends, axis=0).max() < 0.001
    for r in searches.values():
        assert r.converged and r.criterion.feasible
        js = [criterion(DS, TC, x[0], x[1], biped).J for x in r.path]
        assert all(c.feasible for c in (criterion(DS, TC, x[0], x[1], biped) for x in r.path))
        assert np.all(np.diff(js) <= 1e-15)
    grid = np.linspace(0.01, 0.24, 12)
    best = min(c.J for c in (criterion(DS, TC, a, b, biped) for a in grid for b in grid) if c.feasible)
    assert min(r.criterion.J for r in searches.values()) <= best


def test_the_projected_gradient_descent_reaches_the_same_optimum(searches, biped):
    """`--optimiser projected` (steepest descent, the line search's first try eta = 10) ends within 1 mm of the
    default's optimum from the box's centre's neighbourhood, J no lower than the default's by more than 1e-9 of it."""
    from cogait.devices.exoskeleton.pattern_search import search

    slow = search(DS, TC, biped, (0.15, 0.2), optimiser="projected", rate=10.0)
    best = searches[(0.15, 0.2)]
    assert slow.converged and slow.criterion.feasible
    assert abs(slow.x_ed - best.x_ed) < 0.001 and abs(slow.x_sd - best.x_sd) < 0.001
    assert slow.criterion.J >= best.criterion.J * (1.0 - 1e-9)


def test_the_seeds_rule_gets_lost_outside_the_domain_at_a_larger_rate(biped):
    """Eq. (7) with the seed's perpendicular rule reaches the optimum at eta = 0.05 but, at eta = 0.2, steps out of
    the domain and ends there (J = 0), as the issue's independent study found for eta >= 0.1."""
    from cogait.devices.exoskeleton.pattern_search import search

    slow = search(DS, TC, biped, (0.15, 0.2), optimiser="seed", rate=0.05)
    fast = search(DS, TC, biped, (0.15, 0.2), optimiser="seed", rate=0.2)
    assert slow.criterion.feasible and slow.converged
    assert not fast.criterion.feasible and fast.criterion.J == 0.0 and fast.notes


def test_cogait_exoskeleton_pattern_writes_its_contract(tmp_path):
    """`cogait exoskeleton pattern --Ds 0.5 --Tc 0.9 --json` writes x_ed, x_sd, J and zmp_margin_min_m after
    cogait_version, git_commit and config; --dump-config's TOML given back with --config gives the same result."""
    import json

    from cogait.cli.main import main

    out = tmp_path / "pattern.json"
    assert main(["exoskeleton", "pattern", "--Ds", "0.5", "--Tc", "0.9", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert {"cogait_version", "git_commit", "config", "x_ed", "x_sd", "J", "zmp_margin_min_m"} <= set(data)
    assert 0.0 < data["x_ed"] < 0.25 and 0.0 < data["x_sd"] < 0.25 and data["J"] > 0.0


def test_dump_config_runs_again_as_the_same_request(tmp_path, capsys):
    """--dump-config's TOML, given back with --config, resolves to the same request and the same pattern."""
    import json

    from cogait.cli.main import main

    assert main(["exoskeleton", "pattern", "--Ds", "0.48", "--start", "0.15,0.2", "--dump-config"]) == 0
    toml = tmp_path / "p.toml"
    toml.write_text(capsys.readouterr().out)
    first, again = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["exoskeleton", "pattern", "--Ds", "0.48", "--start", "0.15,0.2", "--json", str(first)]) == 0
    assert main(["exoskeleton", "pattern", "--config", str(toml), "--json", str(again)]) == 0
    a, b = json.loads(first.read_text()), json.loads(again.read_text())
    assert a["config"] == b["config"] and a["x_ed"] == b["x_ed"] and a["x_sd"] == b["x_sd"]


@pytest.mark.parametrize("argv", [["--Ds", "2.0"], ["--Ds", "abc"], ["--Tc", "-1"], ["--start", "0.3,0.1"],
                                  ["--start", "0.1"], ["--start", "0.1_5,0.1"], ["--start", "nan,0.1"],
                                  ["--optimiser", "newton"], ["--set", "shape.hip_dip_m=1"]])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, argv):
    """A malformed or out-of-range option: exit 2, one line on stderr naming it, no JSON written."""
    from cogait.cli.main import main

    out = tmp_path / "p.json"
    assert main(["exoskeleton", "pattern", *argv, "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and not out.exists()


def test_the_default_timing_keeps_the_zmp_inside_and_the_seeds_does_not(searches, biped):
    """At the optimum of the default timing (each end of double support overlapped by 0.35 T_d) the ZMP is inside
    the support polygon at every sample; with the seed's timing (no overlap, SEED-NOTES: the polygons before and
    after each phase change share one point) its optimum leaves it."""
    from cogait.devices.exoskeleton.pattern_search import search

    assert min(r.criterion.margin_min_m for r in searches.values()) > 0.0
    seeds = search(DS, TC, biped, (0.2, 0.14), shape=PatternShape(overlap_share=0.0))
    assert seeds.criterion.feasible and seeds.criterion.margin_min_m < 0.0


def test_figures_are_written(tmp_path):
    """--figures DIR writes the J surface and the chosen step's ZMP as PNG files."""
    from cogait.cli.main import main

    assert main(["exoskeleton", "pattern", "--figures", str(tmp_path)]) == 0
    for name in ("pattern_J.png", "pattern_zmp.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(("ds", "tc"), [(0.45, 0.9), (0.54, 0.86), (0.58, 0.8)])
def test_the_seeds_other_gaits_keep_the_zmp_inside_at_their_optimum(biped, ds, tc):
    """Section VI's other gaits (the first and second steps of Fig. 7, the patient's desired gait): the default
    search finds a pattern whose ZMP stays inside the support polygon at 360 samples of the step."""
    from cogait.devices.exoskeleton.pattern_search import search
    from cogait.devices.exoskeleton.zmp import trace

    found = search(ds, tc, biped)
    step = plan_step(ds, tc, found.x_ed, found.x_sd, biped)
    dt = tc / 360
    assert found.criterion.feasible
    assert trace(step_pose(step, biped, np.arange(360) * dt), biped, dt).margin.min() > 0.0
