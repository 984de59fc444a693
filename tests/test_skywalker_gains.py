"""The Skywalker's impedance gains (cogait.devices.skywalker.gains): Table 2's set as the seed's eq. (13) makes it
behave, the tuned set's time scaling, eq. (19)'s order."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.devices.skywalker.gains import GAIN_SETS, PHASES, TIME_SCALE, ImpedanceGains
from cogait.errors import ConfigError


def test_table2s_stance_poles_settle_in_about_2_3_s():
    """Table 2's stance gains put eq. (13)'s poles at -1.75 +- 1.20j (numpy's roots of s^2 + 3.5 s + 4.5): a 2 %
    settling time 4/1.75 = 2.3 s, about three stances (SEED-NOTES 002)."""
    paper = GAIN_SETS["paper"]
    expected = sorted(np.roots([1.0, 3.5, 4.5]), key=lambda r: r.imag)
    assert sorted(paper.poles("stance"), key=lambda r: r.imag) == pytest.approx(expected)
    assert 4.0 / -paper.poles("stance")[0].real == pytest.approx(2.29, abs=0.01)


def test_an_error_under_the_tuned_stance_gains_decays_within_a_tenth_of_a_second():
    """Eq. (13) integrated with the tuned stance gains from a 10 mm error: under 2 mm after 0.1 s and staying
    there, while Table 2's gains leave it above 8 mm."""
    def after(gains, t_end=0.1, dt=1e-5):
        b, k = gains.of("stance")
        e, v, worst = 0.01, 0.0, 0.0
        for i in range(int(round(t_end / dt)) * 3):
            v += dt * (-b * v - k * e)
            e += dt * v
            if i * dt >= t_end:
                worst = max(worst, abs(e))
        return worst
    assert after(GAIN_SETS["tuned"]) < 0.002
    assert after(GAIN_SETS["paper"]) > 0.008


def test_the_time_scaling_keeps_each_phases_damping_and_multiplies_its_poles():
    """Scaling by alpha: the same damping ratio in each phase, poles alpha times farther out."""
    paper, tuned = GAIN_SETS["paper"], GAIN_SETS["tuned"]
    for phase in PHASES:
        assert tuned.damping_ratio(phase) == pytest.approx(paper.damping_ratio(phase))
        assert tuned.poles(phase) == pytest.approx(tuple(TIME_SCALE * p for p in paper.poles(phase)))


def test_eq19s_order_is_required():
    """B and K each ordered heel-strike > stance > toe-off (eq. 19); a set that is not is refused."""
    with pytest.raises(ConfigError, match="eq. 19"):
        ImpedanceGains(stance_b_per_s=5.0)
    with pytest.raises(ConfigError, match="k_per_s2"):
        ImpedanceGains(toe_off_k_per_s2=5.0)
