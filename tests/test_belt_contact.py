"""The belt contact (cogait.models.belt_contact): Hunt-Crossley's restitution against its closed-form estimate, a
push that never pulls, the friction cone, and a fixed step through the impact without blow-up."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.errors import ConfigError
from cogait.models.belt_contact import BeltContact, contact_force


def _drop(mass, speed, contact, dt, gravity=0.0):
    """A point mass landing at ``speed`` on the contact, semi-implicit Euler at ``dt``: (exit speed, the largest
    energy it had in contact beyond its landing energy, the peak force)."""
    p = contact.pack()
    z, v = 0.0, -speed
    landing = 0.5 * mass * speed ** 2
    worst, peak = -np.inf, 0.0
    for _ in range(int(1.0 / dt)):
        normal, _ = contact_force(-z, -v, 0.0, p)
        v += dt * (normal / mass - gravity)
        z += dt * v
        peak = max(peak, normal)
        if z < 0.0:
            worst = max(worst, 0.5 * mass * v * v + 0.5 * 0.0 - landing)
        elif v > 0.0 and peak > 0.0:
            return v, worst, peak
    raise AssertionError("the mass never left the contact")


@pytest.mark.parametrize("speed", [0.2, 0.5])
def test_restitution_follows_hunt_and_crossleys_estimate(speed):
    """With small losses the exit speed over the landing speed is 1 - (2/3) alpha v (Hunt & Crossley 1975), to 1 %
    of the speed, with a fine step."""
    contact = BeltContact(damping_s_per_m=0.2)
    out, _, _ = _drop(5.0, speed, contact, 1e-6)
    assert out / speed == pytest.approx(1.0 - 2.0 / 3.0 * 0.2 * speed, abs=0.01)


def test_a_fixed_control_step_goes_through_the_impact():
    """A 5 kg heel landing at 0.5 m/s on the default contact, stepped at 0.25 ms: the exit speed within 3 % of a
    1 us step's, no energy gained in contact, a finite peak force."""
    contact = BeltContact()
    fine, _, fine_peak = _drop(5.0, 0.5, contact, 1e-6)
    coarse, gained, peak = _drop(5.0, 0.5, contact, 2.5e-4)
    assert coarse == pytest.approx(fine, rel=0.03) and gained <= 0.0
    assert np.isfinite(peak) and peak == pytest.approx(fine_peak, rel=0.05)


def test_the_surface_only_pushes_and_the_belt_drags_within_the_cone():
    """N >= 0 everywhere (0 out of contact, 0 where the damping would pull at a fast rebound); |F_t| <= mu N, and
    F_t = c_t slip below the cone."""
    p = BeltContact().pack()
    rng = np.random.default_rng(0)
    for depth, rate, slip in zip(rng.uniform(-0.01, 0.01, 2000), rng.uniform(-3, 3, 2000), rng.uniform(-2, 2, 2000),
                                 strict=True):
        normal, tangential = contact_force(depth, rate, slip, p)
        assert normal >= 0.0 and abs(tangential) <= 0.8 * normal + 1e-12
        if depth <= 0.0:
            assert normal == 0.0 and tangential == 0.0
    assert contact_force(0.005, -1.0, 0.0, p) == (0.0, 0.0)  # rebounding faster than 1/alpha: no pull
    normal, tangential = contact_force(0.005, 0.0, 1e-3, p)
    assert tangential == pytest.approx(5.0) and normal == pytest.approx(1.4e6 * 0.005 ** 1.5)


def test_a_bad_contact_is_refused():
    """A non-positive stiffness or a negative friction: ConfigError naming the field."""
    with pytest.raises(ConfigError, match="stiffness"):
        BeltContact(stiffness_n_per_m_n=0.0)
    with pytest.raises(ConfigError, match="friction"):
        BeltContact(friction=-0.1)
