"""The default adaptation beyond the patient it was tuned on: weaker and stiffer patients, the seed's estimator.

Every trial is one of Table I's (the seed's 10/10/7 desired gaits, cogait's configuration) with the
patient's spring stiffness scaled or the estimator swapped; the claims are the issue's goals, or for the
seed's estimator that nothing runs away.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cogait.devices.lokomat.scenario import SensorNoise
from cogait.patient.stance_load import PrescribedStanceLoad
from cogait.sim.reproduce import COLUMNS, DESIRED_TRAJECTORIES, TRIALS_PER_ALGORITHM, trial_config

GOALS = {"hip_error_change": -0.8, "knee_error_change": -0.6, "hip_torque_change": -0.7, "knee_torque_change": -0.7}


def _table1_trials(run_trial, algorithm: str, stiffness_scale: float, estimator: str | None = None,
                   treadmill: PrescribedStanceLoad | None = None, noise: SensorNoise | None = None) -> np.ndarray:
    """(trials, 4) of the four columns for the algorithm's Table I trials with the patient's stiffness scaled."""
    rows = []
    for i in range(TRIALS_PER_ALGORITHM[algorithm]):
        config = trial_config(algorithm, DESIRED_TRAJECTORIES[i], "cogait", i)
        p = config.patient
        patient = dataclasses.replace(p, hip_stiffness_nm_per_rad=p.hip_stiffness_nm_per_rad * stiffness_scale,
                                      knee_stiffness_nm_per_rad=p.knee_stiffness_nm_per_rad * stiffness_scale)
        config = dataclasses.replace(config, patient=patient, estimator=estimator or config.estimator,
                                     treadmill=treadmill or config.treadmill, noise=noise or config.noise)
        rows.append([run_trial(config).metrics[c] for c in COLUMNS])
    return np.array(rows)


@pytest.mark.parametrize("stiffness_scale", [0.5, 3.0])
@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
def test_defaults_meet_the_goals_for_weaker_and_stiffer_patients(algorithm, stiffness_scale, run_trial):
    """With half or three times the default patient stiffness each law's Table I means still meet the issue's goals."""
    means = _table1_trials(run_trial, algorithm, stiffness_scale).mean(axis=0)
    for col, mean in zip(COLUMNS, means, strict=True):
        assert mean <= GOALS[col], (col, mean)


@pytest.mark.parametrize("stiffness_scale", [1.0, 2.0])
@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
def test_seed_estimator_with_its_default_w_never_runs_away(algorithm, stiffness_scale, run_trial):
    """With the double moving average (and the smaller w it gets) every column falls in every Table I trial, up to
    twice the default stiffness, and the interaction torque falls by at least 15 % on average."""
    rows = _table1_trials(run_trial, algorithm, stiffness_scale, "double_moving_average")
    assert np.all(rows < 0.0), rows.max(axis=0)
    assert rows[:, 2:].mean() <= -0.15, rows.mean(axis=0)


@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
def test_defaults_meet_the_goals_with_the_treadmill_carrying_weight(algorithm, run_trial):
    """With the stance-phase treadmill load on (20 % of body weight) each law's Table I means still meet the goals."""
    means = _table1_trials(run_trial, algorithm, 1.0, treadmill=PrescribedStanceLoad(enabled=True)).mean(axis=0)
    for col, mean in zip(COLUMNS, means, strict=True):
        assert mean <= GOALS[col], (col, mean)


def _held_out_gaits(count: int = 20) -> list[dict]:
    """Desired gaits drawn once (seed 2026) over the protocol's spread, none of them Table I's: a in [0.9, 1.1],
    one c in [0.95, 1.05], d in [-5, 5] deg."""
    rng = np.random.default_rng(2026)
    gaits = []
    for _ in range(count):
        a1, a2 = rng.uniform(0.9, 1.1, 2)
        c = rng.uniform(0.95, 1.05)
        d1, d2 = rng.uniform(-5.0, 5.0, 2)
        gaits.append({"a1": a1, "c1": c, "d1": d1, "a2": a2, "c2": c, "d2": d2})
    return gaits


@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
def test_defaults_meet_the_goals_on_held_out_patients(algorithm, run_trial):
    """On 20 desired gaits the defaults were not tuned on (other seeds too) each law's means still meet the goals."""
    rows = np.array([[run_trial(trial_config(algorithm, gait, "cogait", 100 + i)).metrics[c] for c in COLUMNS]
                     for i, gait in enumerate(_held_out_gaits())])
    for col, mean in zip(COLUMNS, rows.mean(axis=0), strict=True):
        assert mean <= GOALS[col], (col, mean)


def test_force_sensor_drift_is_what_the_double_moving_average_is_robust_to(run_trial):
    """With the force sensors drifting 10 N per sqrt(min), the inverse law's Table I means move by less than 0.05
    with the seed's double moving average, but the compensated baseline's hip error change worsens by more than
    0.05 (while still meeting the goals): the trade-off of the seed's section II-D."""
    drifting = SensorNoise(force_drift_n_per_sqrt_min=10.0)
    for estimator, moves in (("double_moving_average", False), ("compensated_baseline", True)):
        clean = _table1_trials(run_trial, "inverse", 1.0, estimator).mean(axis=0)
        drift = _table1_trials(run_trial, "inverse", 1.0, estimator, noise=drifting).mean(axis=0)
        if moves:
            assert drift[0] - clean[0] > 0.05, (clean, drift)
            for col, mean in zip(COLUMNS, drift, strict=True):
                assert mean <= GOALS[col], (col, mean)
        else:
            assert np.all(np.abs(drift - clean) < 0.05), (clean, drift)
