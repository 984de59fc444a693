"""Adaptation laws of Jezernik 2004 (cogait.adaptation): Z factors, the impedance and closed-loop models, the laws'
direction on synthetic strides, and the optimisers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cogait.adaptation.base import StrideData
from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.adaptation.jezernik2004.coupling import couple
from cogait.adaptation.jezernik2004.direct_dynamics import (
    HARMONICS,
    DirectDynamicsLaw,
    closed_loop_acceleration,
    inertia_solve,
)
from cogait.adaptation.jezernik2004.fit import z_factor
from cogait.adaptation.jezernik2004.impedance import ImpedanceLaw, impedance_deviation
from cogait.adaptation.jezernik2004.inverse_dynamics import InverseDynamicsLaw
from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.adaptation.jezernik2004.reference_torque import reference_profile
from cogait.adaptation.jezernik2004.residuals import IMPEDANCE, held_residual_terms, n_rows, residual
from cogait.adaptation.jezernik2004.settings import AdaptationSettings
from cogait.adaptation.optim import no_projection
from cogait.adaptation.optim.levenberg_marquardt import levenberg_marquardt
from cogait.adaptation.optim.steepest_descent import steepest_descent
from cogait.body.anthropometry import Person, seed_rule_leg_segments
from cogait.devices.lokomat.config import LokomatHardware, default_adaptation
from cogait.devices.lokomat.gains import ImpedanceGains
from cogait.errors import ConfigError
from cogait.gait.nominal import NominalGait
from cogait.gait.phase_table import phase_table_of
from cogait.models.two_link import mass_matrix

GAIT = NominalGait()
PERIOD = GAIT.stride_period_s
M_BINS = 100
TIMES = (np.arange(M_BINS) + 0.5) * (PERIOD / M_BINS)  # phase-bin centres, as simulate() hands them over
#: PAT+ORT model of the default patient with the seed's 10.6 %/6.4 % rule (what simulate() gives the laws).
MODEL = seed_rule_leg_segments(Person()).combined_with(LokomatHardware().orthosis).pack()
PATIENT_STIFFNESS = np.array([150.0, 80.0])  # VirtualPatient's defaults [N m/rad]
NOMINAL = TrajectoryParams()


# --- Z factors (eqs. 10, 14) -------------------------------------------------------------------------------------

def test_z_factor_closed_forms():
    """Z = |t - a| / sqrt(|t|^2 + |a|^2): 0 for a perfect fit, 1 for no change, sqrt 2 for the opposite change."""
    rng = np.random.default_rng(1)
    t = rng.normal(size=(50, 2))
    np.testing.assert_array_equal(z_factor(t, t), [0.0, 0.0])
    np.testing.assert_allclose(z_factor(t, -t), [np.sqrt(2.0)] * 2, rtol=1e-15)
    np.testing.assert_allclose(z_factor(t, np.zeros_like(t)), [1.0, 1.0], rtol=1e-15)
    for alpha in (0.5, 2.0, -0.3):
        want = abs(1.0 - alpha) / np.sqrt(1.0 + alpha**2)  # a = alpha t
        np.testing.assert_allclose(z_factor(t, alpha * t), [want] * 2, rtol=1e-12)
    np.testing.assert_array_equal(z_factor(np.zeros((5, 2)), np.zeros((5, 2))), [0.0, 0.0])


def test_z_factor_bounded():
    """Z lies in [0, sqrt 2] for any target and achieved change (|t - a|^2 <= 2 (|t|^2 + |a|^2))."""
    rng = np.random.default_rng(2)
    for _ in range(200):
        z = z_factor(rng.normal(size=(20, 2)) * rng.uniform(0, 5), rng.normal(size=(20, 2)) * rng.uniform(0, 5))
        assert np.all((z >= 0.0) & (z <= np.sqrt(2.0) + 1e-12))


# --- the periodic models behind the impedance and direct laws ----------------------------------------------------

@pytest.mark.parametrize("k", [0, 1, 3])
def test_impedance_deviation_solves_spring_damper(k):
    """impedance_deviation is the periodic e of K e + D e' = tau: for tau = A sin(w t), e = A Im(e^iwt / (K + iwD))."""
    stiffness, damping = np.array([400.0, 250.0]), np.array([20.0, 10.0])
    omega = 2.0 * np.pi * k / PERIOD
    amplitude = np.array([12.0, -7.0])
    phase = 0.3
    tau = amplitude * np.sin(omega * TIMES[:, None] + phase) + 2.0  # plus a constant (k = 0 term)
    e = impedance_deviation(tau, stiffness, damping, PERIOD)
    response = stiffness + 1j * omega * damping
    want = (amplitude * np.imag(np.exp(1j * (omega * TIMES[:, None] + phase)) / response)
            + 2.0 / stiffness)
    np.testing.assert_allclose(e, want, atol=1e-12)
    # and the residual of the ODE, with the analytic derivative, vanishes
    de = amplitude * np.imag(1j * omega * np.exp(1j * (omega * TIMES[:, None] + phase)) / response)
    np.testing.assert_allclose(stiffness * e + damping * de, tau, atol=1e-9)


@pytest.mark.parametrize("k", [1, 2, HARMONICS])
def test_closed_loop_acceleration_solves_mass_spring_damper(k):
    """closed_loop_acceleration is e'' of the periodic e of K e + D e' + M e'' = tau (closed form per harmonic)."""
    stiffness, damping, inertia = np.array([1630.0, 700.0]), np.array([54.0, 22.0]), np.array([1.6, 0.4])
    omega = 2.0 * np.pi * k / PERIOD
    amplitude = np.array([10.0, 4.0])
    tau = amplitude * np.cos(omega * TIMES[:, None])
    acc = closed_loop_acceleration(tau, stiffness, damping, inertia, PERIOD)
    response = stiffness + 1j * omega * damping - inertia * omega**2
    e = amplitude * np.real(np.exp(1j * omega * TIMES[:, None]) / response)
    np.testing.assert_allclose(acc, -(omega**2) * e, atol=1e-10)
    # check the ODE too: K e + D e' + M e'' = tau
    de = amplitude * np.real(1j * omega * np.exp(1j * omega * TIMES[:, None]) / response)
    np.testing.assert_allclose(stiffness * e + damping * de + inertia * acc, tau, atol=1e-8)


def test_closed_loop_acceleration_is_band_limited():
    """Harmonics above HARMONICS are dropped: a pure harmonic HARMONICS + 2 gives zero acceleration; constants too."""
    tau = 5.0 * np.sin(2.0 * np.pi * (HARMONICS + 2) * TIMES[:, None] / PERIOD) + np.array([3.0, -1.0])
    acc = closed_loop_acceleration(tau, np.array([1500.0, 800.0]), np.array([50.0, 25.0]), np.array([1.5, 0.4]),
                                   PERIOD)
    np.testing.assert_allclose(acc, 0.0, atol=1e-10)


def test_inertia_solve_equals_mass_matrix_solve():
    """inertia_solve(q, tau) is M(q)^-1 tau per sample (checked against mass_matrix and numpy.linalg.solve)."""
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-0.3, 0.6, 30), rng.uniform(0.0, 1.2, 30)])
    tau = rng.normal(scale=10.0, size=(30, 2))
    got = inertia_solve(q, tau, MODEL)
    want = np.array([np.linalg.solve(mass_matrix(qk, MODEL), tk) for qk, tk in zip(q, tau, strict=True)])
    np.testing.assert_allclose(got, want, rtol=1e-10)


# --- each law moves toward what a spring-like patient wants --------------------------------------------------------

def _laws(settings_for=default_adaptation) -> dict:
    gains = ImpedanceGains()
    return {
        "inverse": InverseDynamicsLaw(MODEL, GAIT, settings_for("inverse")),
        "direct": DirectDynamicsLaw(MODEL, GAIT, settings_for("direct"), np.array([1500.0, 800.0]),
                                    np.array([50.0, 25.0])),
        "impedance": ImpedanceLaw(gains.stiffness(), gains.damping(), MODEL, GAIT, settings_for("impedance")),
    }


def _spring_stride(desired: TrajectoryParams, current: TrajectoryParams = NOMINAL) -> StrideData:
    """A stride whose estimated active torque is the patient's spring torque K (q_des - q_ref) on the reference."""
    tau_hat = PATIENT_STIFFNESS * (desired.angles(GAIT, TIMES) - current.angles(GAIT, TIMES))
    return StrideData(TIMES, tau_hat, current.pack(), PERIOD)


WISHES = {"d1": ({"d1": 3.0}, 2), "a1": ({"a1": 1.05}, 0), "d2": ({"d2": -3.0}, 5), "a2": ({"a2": 0.95}, 3)}


@pytest.mark.parametrize("wish", list(WISHES))
@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
def test_law_moves_wished_parameter_toward_patient(algorithm, wish):
    """With cogait's defaults each law moves the wished parameter toward the patient, by less than twice the wish
    (the loop gain w K_patient / K_model in (0, 2)), and stays inside the bounds."""
    values, index = WISHES[wish]
    desired = TrajectoryParams.from_degrees(**values)
    law = _laws()[algorithm]
    new, diagnostics = law.adapt(_spring_stride(desired))
    wanted = desired.pack()[index] - NOMINAL.pack()[index]
    moved = new[index] - NOMINAL.pack()[index]
    assert 0.0 < moved / wanted < 2.0
    lower, upper = law.settings.bounds.arrays()
    assert np.all((new >= lower) & (new <= upper))
    assert new[1] == new[4]  # coupled period
    assert all(0.0 <= z <= np.sqrt(2.0) + 1e-12 for z in diagnostics.values())


def test_no_active_torque_no_change():
    """A zero active-torque estimate leaves every law's parameters where they are (the fit's fixed point)."""
    current = TrajectoryParams.from_degrees(a1=1.04, d1=2.0, a2=0.97, d2=-1.0)
    data = StrideData(TIMES, np.zeros((M_BINS, 2)), current.pack(), PERIOD)
    for algorithm, law in _laws().items():
        new, _ = law.adapt(data)
        np.testing.assert_allclose(new, current.pack(), atol=1e-9, err_msg=algorithm)


@pytest.mark.parametrize("wish", ["a1", "a2"])
def test_direct_law_signs_of_eq12_and_eq11(wish):
    """Eq. (12) as printed (-M^-1 tau_hat) moves an amplitude toward a spring-like patient; eq. (11)'s +M^-1
    tau_hat moves it away (adaptation.jezernik2004.signs)."""
    def reading(model):
        return lambda algorithm: dataclasses.replace(default_adaptation(algorithm), acceleration_model=model,
                                                     torque_model="full")

    index = {"a1": 0, "a2": 3}[wish]
    stride = _spring_stride(TrajectoryParams.from_degrees(**{wish: 1.05}))
    toward, _ = _laws(reading("open_loop"))["direct"].adapt(stride)
    away, _ = _laws(reading("open_loop_eq11"))["direct"].adapt(stride)
    assert toward[index] > 1.0 > away[index]


def test_impedance_law_offset_step_is_closed_form():
    """A pure offset wish dd under impedance K gives the step w K_patient dd / K exactly (constant delta e)."""
    gains = ImpedanceGains()
    law = _laws()["impedance"]
    new, diagnostics = law.adapt(_spring_stride(TrajectoryParams.from_degrees(d1=3.0, d2=-2.0)))
    w = law.settings.extent_w
    want = w * PATIENT_STIFFNESS / gains.stiffness() * np.radians([3.0, -2.0])
    np.testing.assert_allclose(new[[2, 5]], want, rtol=1e-6)
    np.testing.assert_allclose(new[[0, 1, 3, 4]], 1.0, atol=1e-9)
    assert diagnostics["z1"] < 1e-6 and diagnostics["z2"] < 1e-6


# --- the optimisers -----------------------------------------------------------------------------------------------

def _impedance_cost(p: np.ndarray, target: np.ndarray) -> float:
    """|q(p) - target|^2 with eq. (5) evaluated independently (TrajectoryParams.angles, each joint its own c)."""
    return float(np.sum((TrajectoryParams.from_array(p).angles(GAIT, TIMES) - target) ** 2))


def _optimise(name: str, p0, target, bounds: ParameterBounds, iterations: int):
    """A generic optimiser on the impedance law's residual (eq. 20), as the laws' fit calls it."""
    lower, upper = bounds.arrays()
    options = np.array([0.0, 1.0])
    table = phase_table_of(GAIT)
    held = held_residual_terms(IMPEDANCE, TIMES, p0, table, PERIOD, options)
    args = (IMPEDANCE, TIMES, target, np.zeros((M_BINS, 2)), np.ones(2), table, PERIOD, MODEL, options, p0, held)
    rows = n_rows(IMPEDANCE, M_BINS)
    if name == "levenberg_marquardt":
        return levenberg_marquardt(residual, p0, lower, upper, iterations, 1e-3, rows, args, no_projection)
    return steepest_descent(residual, p0, lower, upper, iterations, 0.5, 0.8, rows, args, no_projection)


TRUE_PARAMS = TrajectoryParams.from_degrees(a1=1.08, c1=1.04, d1=3.0, a2=0.93, c2=0.97, d2=-2.0)


def test_levenberg_marquardt_recovers_exact_parameters():
    """For a target that is exactly an eq.-(5) trajectory, LM reaches its parameters: to 1e-8 on the fit's own
    (phase-table) reference, to the table's 1e-5 on the exact Fourier one."""
    m = TIMES.shape[0]
    own = np.empty((m, 2))
    reference_profile(TIMES, TRUE_PARAMS.pack(), phase_table_of(GAIT), PERIOD, own, np.empty((m, 2, 6)),
                      np.empty((m, 2)), np.empty((m, 2, 6)))
    p, _ = _optimise("levenberg_marquardt", NOMINAL.pack(), own, ParameterBounds(), 20)
    np.testing.assert_allclose(p, TRUE_PARAMS.pack(), atol=1e-8)
    exact = TRUE_PARAMS.angles(GAIT, TIMES)
    p, _ = _optimise("levenberg_marquardt", NOMINAL.pack(), exact, ParameterBounds(), 20)
    np.testing.assert_allclose(p, TRUE_PARAMS.pack(), atol=1e-5)
    assert _impedance_cost(p, exact) < 1e-10


@pytest.mark.parametrize("name", ["levenberg_marquardt", "steepest_descent"])
def test_optimisers_reduce_cost(name):
    """Both optimisers lower the IMPEDANCE cost from the start, by at least 90 % in 10 iterations."""
    target = TRUE_PARAMS.angles(GAIT, TIMES)
    p0 = NOMINAL.pack()
    p, _ = _optimise(name, p0, target, ParameterBounds(), 10)
    assert _impedance_cost(p, target) < 0.1 * _impedance_cost(p0, target)


@pytest.mark.parametrize("name", ["levenberg_marquardt", "steepest_descent"])
def test_optimisers_respect_bounds(name):
    """A target beyond the bounds (d1 = 20 deg, bound 15) gives parameters inside them, d1 on its bound."""
    target = TrajectoryParams.from_degrees(a1=1.08, d1=20.0, a2=0.93, d2=-2.0).angles(GAIT, TIMES)
    bounds = ParameterBounds()
    lower, upper = bounds.arrays()
    p, _ = _optimise(name, NOMINAL.pack(), target, bounds, 10)
    assert np.all((p >= lower) & (p <= upper))
    assert p[2] == pytest.approx(upper[2], abs=1e-9)
    assert _impedance_cost(p, target) < _impedance_cost(NOMINAL.pack(), target)


@pytest.mark.parametrize("name", ["levenberg_marquardt", "steepest_descent"])
def test_optimisers_return_the_residual_at_their_result(name):
    """The residual an optimiser returns is q(p) - target at the parameters it returns (eq. 5 evaluated apart)."""
    target = TrajectoryParams.from_degrees(a1=1.08, d1=20.0, a2=0.93, d2=-2.0).angles(GAIT, TIMES)
    p, r = _optimise(name, NOMINAL.pack(), target, ParameterBounds(), 10)
    np.testing.assert_allclose(r.reshape(-1, 2), TrajectoryParams.from_array(p).angles(GAIT, TIMES) - target,
                               atol=1e-5 * np.ptp(target))


def test_couple_is_weighted_sum_and_clipped():
    """couple() sets c1 = c2 = w1 c1 + w2 c2 and clips to the bounds (section II-C)."""
    # a range of motion wide enough to stay out of the way
    settings = AdaptationSettings(period_weights=(0.3, 0.7), bounds=ParameterBounds(hip_range_deg=(-60.0, 150.0),
                                                                                  knee_range_deg=(-60.0, 150.0)))
    p = np.array([1.0, 0.9, 0.01, 1.0, 1.1, 0.02])
    wide = np.array([-1.0, 1.0, -1.0, 1.0])
    out = couple(p, settings, wide * 0.01)
    assert out[1] == out[4] == pytest.approx(0.3 * 0.9 + 0.7 * 1.1)
    lower, upper = settings.bounds.arrays()
    far = np.array([2.0, 1.9, 0.5, 0.2, 1.9, -0.5])
    np.testing.assert_array_equal(couple(far, settings, wide * 0.01),
                                  np.clip(np.r_[2.0, 1.9, 0.5, 0.2, 1.9, -0.5], lower, upper))


# --- settings validation --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs", [
    {"extent_w": -0.1}, {"extent_w": 11.0}, {"extent_w": float("nan")}, {"optimiser": "adam"},
    {"iterations": 0}, {"step_scale": 0.0}, {"step_decay": 0.0}, {"step_decay": 1.5},
    {"period_weights": (0.7, 0.7)}, {"period_weights": (-0.5, 1.5)}, {"torque_model": "exact"},
    {"acceleration_model": "feedforward"}, {"offset_extent_w": -1.0},
], ids=lambda kw: "-".join(f"{k}={v}" for k, v in kw.items()))
def test_settings_reject_bad_values(kwargs):
    """AdaptationSettings rejects out-of-range or unknown values with ConfigError naming the field."""
    field = next(iter(kwargs))
    with pytest.raises(ConfigError, match=field):
        AdaptationSettings(**kwargs)


def test_settings_reject_fractional_iterations():
    """The iteration count K of eqs. (8)-(9) must be an integer: 2.5 is a ConfigError."""
    with pytest.raises(ConfigError, match="iterations"):
        AdaptationSettings(iterations=2.5)


@pytest.mark.parametrize("kwargs", [{"hip_a": (1.2, 0.8)}, {"knee_c": (0.4, 1.0)}, {"hip_d_deg": (-40.0, 0.0)},
                                    {"knee_range_deg": (30.0, 20.0)}, {"hip_range_deg": (-100.0, 40.0)},
                                    {"knee_range_deg": (-10.0, 200.0)}])
def test_bounds_reject_inverted_or_unphysical(kwargs):
    """ParameterBounds rejects low > high and ranges beyond the physical limits with ConfigError naming the field."""
    with pytest.raises(ConfigError, match=next(iter(kwargs))):
        ParameterBounds(**kwargs)


@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
@pytest.mark.parametrize("c_wish", [0.96, 1.04])
def test_each_law_moves_c_toward_a_period_wish(algorithm, c_wish):
    """A patient wanting another period (both c) gets a coupled c moved toward it, c1 = c2 afterwards."""
    desired = TrajectoryParams.from_degrees(c1=c_wish, c2=c_wish)
    new, _ = _laws()[algorithm].adapt(_spring_stride(desired))
    assert new[1] == new[4]
    assert (new[1] - 1.0) * (c_wish - 1.0) > 0.0


def test_coupled_period_stays_inside_both_joints_bounds():
    """With different hip and knee c bounds the shared c is clipped to their intersection."""
    from cogait.adaptation.jezernik2004.coupling import couple
    from cogait.adaptation.jezernik2004.settings import AdaptationSettings

    settings = AdaptationSettings(bounds=ParameterBounds(hip_c=(0.8, 1.5), knee_c=(0.8, 1.25)))
    p = np.array([1.0, 1.4, 0.0, 1.0, 1.4, 0.0])
    out = couple(p, settings, np.array([-0.1, 0.4, 0.0, 1.2]))
    assert out[1] == out[4] == 1.25
    with pytest.raises(ConfigError, match="knee_c"):
        ParameterBounds(hip_c=(0.8, 0.9), knee_c=(1.0, 1.2))


# --- range of motion ------------------------------------------------------------------------------------------------

def test_range_of_motion_moves_offset_the_least():
    """couple() moves d just enough that a min(phi_gen) + d and a max(phi_gen) + d lie inside the range of motion."""
    settings = AdaptationSettings(bounds=ParameterBounds(knee_range_deg=(-10.0, 90.0)))
    extremes = np.radians([-6.0, 23.0, -3.0, 67.0])
    p = np.array([1.0, 1.0, 0.0, 1.3, 1.0, np.radians(-15.0)])  # inside the boxes, knee down to -18.9 deg
    out = couple(p, settings, extremes)
    assert np.degrees(out[3] * extremes[2] + out[5]) == pytest.approx(-10.0, abs=1e-12)
    assert out[3] == 1.3 and out[0] == 1.0 and out[2] == 0.0
    inside = np.array([1.0, 1.0, np.radians(3.0), 1.0, 1.0, np.radians(-5.0)])
    np.testing.assert_array_equal(couple(inside, settings, extremes), inside)


def test_range_of_motion_caps_an_amplitude_that_cannot_fit():
    """An amplitude whose swing exceeds the range of motion is cut to fill it exactly, d then centred on it."""
    settings = AdaptationSettings(bounds=ParameterBounds(hip_range_deg=(-10.0, 20.0), hip_a=(0.3, 1.3)))
    extremes = np.radians([-6.0, 23.0, -3.0, 67.0])
    out = couple(np.array([1.2, 1.0, 0.0, 1.0, 1.0, 0.0]), settings, extremes)
    assert out[0] == pytest.approx(30.0 / 29.0, rel=1e-12)
    low, high = np.degrees(out[0] * extremes[:2] + out[2])
    assert (low, high) == (pytest.approx(-10.0, abs=1e-9), pytest.approx(20.0, abs=1e-9))


@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
def test_law_never_asks_for_a_knee_beyond_its_range(algorithm):
    """A patient pushing toward a hyperextended knee (d2 = -25 deg) gets a reference that stays above -10 deg."""
    from cogait.adaptation.jezernik2004.coupling import angle_extremes

    desired = TrajectoryParams.from_degrees(a2=1.2, d2=-25.0)
    law = _laws()[algorithm]
    extremes = angle_extremes(law._table)
    p = NOMINAL.pack()
    for _ in range(15):
        p, _ = law.adapt(_spring_stride(desired, TrajectoryParams.from_array(p)))
        assert np.degrees(p[3] * extremes[2] + p[5]) >= -10.0 - 1e-9
    assert p[5] < np.radians(-3.0)  # the law did move toward the wish, as far as the range allows


@pytest.mark.parametrize(("bounds", "field"), [
    (ParameterBounds(hip_range_deg=(0.0, 5.0)), "hip_range_deg"),  # excludes the nominal hip
    (ParameterBounds(knee_range_deg=(-5.0, 70.0), knee_a=(1.1, 1.3)), "knee_range_deg"),  # no a >= 1.1 fits
    (ParameterBounds(knee_range_deg=(-5.0, 75.0), knee_d_deg=(10.0, 15.0)), "knee_range_deg"),  # no d >= 10 fits
])
@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
def test_law_refuses_a_range_of_motion_that_cannot_keep_the_boxes(algorithm, bounds, field):
    """A law refuses (ConfigError naming the range) a range of motion that excludes the nominal reference or leaves
    no amplitude or offset of the therapist's boxes inside it."""
    settings = dataclasses.replace(default_adaptation(algorithm), bounds=bounds)
    build = {"inverse": lambda: InverseDynamicsLaw(MODEL, GAIT, settings),
             "direct": lambda: DirectDynamicsLaw(MODEL, GAIT, settings, np.array([1500.0, 800.0]),
                                                 np.array([50.0, 25.0])),
             "impedance": lambda: ImpedanceLaw(np.array([400.0, 250.0]), np.array([20.0, 10.0]), MODEL, GAIT,
                                               settings)}[algorithm]
    with pytest.raises(ConfigError, match=field):
        build()


def test_default_range_of_motion_keeps_the_boxes():
    """With the default bounds every amplitude and offset the range of motion lets through stays in its box."""
    from cogait.adaptation.jezernik2004.coupling import angle_extremes

    settings = AdaptationSettings()
    extremes = angle_extremes(phase_table_of(GAIT))
    lower, upper = settings.bounds.arrays()
    rng = np.random.default_rng(7)
    for _ in range(200):
        out = couple(rng.uniform(lower - 0.5, upper + 0.5), settings, extremes)
        assert np.all(out >= lower - 1e-12) and np.all(out <= upper + 1e-12)
