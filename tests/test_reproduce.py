"""Table I reproduction (cogait.sim.reproduce): statistics, the seed's printed numbers, the protocol, the contract."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.adaptation.jezernik2004.parameterisation import PARAM_NAMES, TrajectoryParams
from cogait.sim.reproduce import (
    ALGORITHMS,
    COLUMNS,
    CONFIGURATIONS,
    DESIRED_TRAJECTORIES,
    SEED_TABLE1,
    SEED_WILCOXON_P_MIN,
    TRIALS_PER_ALGORITHM,
    Table1Report,
    holm_adjusted,
    summarise,
    trial_config,
    wilcoxon_by_column,
)

# the seed paper beside the checkout (../shared/seeds), or where COGAIT_SEEDS points
SEED_FILE = Path(os.environ.get("COGAIT_SEEDS", Path(__file__).resolve().parents[2] / "shared" / "seeds"),
                 "000_d10e49001903fded.txt")
SEED_ROWS = {"inverse": "Indirect dynamics based", "direct": "Direct dynamics based",
             "impedance": "Impedance control based"}


def _rows(rng: np.random.Generator, n: int, shift: float = 0.0) -> list[dict]:
    return [{col: float(rng.normal(-0.5 + shift, 0.2)) for col in COLUMNS} | {"algorithm": "x"} for _ in range(n)]


def _seed_text() -> str:
    if not SEED_FILE.exists():
        pytest.skip(f"seed text not available at {SEED_FILE}")
    return SEED_FILE.read_text(encoding="utf-8")


# --- statistics -----------------------------------------------------------------------------------------------------

def test_summarise_is_mean_and_sample_sd():
    """summarise gives, per column, numpy's mean and sample SD (ddof = 1) over the trials."""
    rows = _rows(np.random.default_rng(0), 9)
    out = summarise(rows)
    assert set(out) == set(COLUMNS)
    for col in COLUMNS:
        x = np.array([r[col] for r in rows])
        assert out[col]["mean"] == pytest.approx(x.mean(), rel=1e-12)
        assert out[col]["sd"] == pytest.approx(x.std(ddof=1), rel=1e-12)
    assert summarise(rows[:1])[COLUMNS[0]]["sd"] == 0.0


def test_wilcoxon_by_column_pairs_trials():
    """wilcoxon_by_column equals scipy's paired signed-rank test column by column."""
    rng = np.random.default_rng(1)
    inverse, direct = _rows(rng, 10), _rows(rng, 10, shift=0.1)
    out = wilcoxon_by_column(inverse, direct)
    for col in COLUMNS:
        x = [r[col] for r in inverse]
        y = [r[col] for r in direct]
        assert out[col] == pytest.approx(stats.wilcoxon(x, y).pvalue, rel=1e-12)


def test_wilcoxon_exact_closed_form():
    """Ten pairs all differing the same way give the exact two-sided p = 2 / 2^10; identical trials give p = 1."""
    inverse = [dict.fromkeys(COLUMNS, -0.5 - 0.01 * i) for i in range(10)]
    direct = [dict.fromkeys(COLUMNS, -0.3 + 0.02 * i) for i in range(10)]
    for p in wilcoxon_by_column(inverse, direct).values():
        assert p == pytest.approx(2.0 / 2**10, rel=1e-12)
    assert all(p == 1.0 for p in wilcoxon_by_column(inverse, inverse).values())


def test_holm_adjustment_by_hand():
    """holm_adjusted multiplies the k-th smallest of m p-values by m - k + 1, keeps them monotone, caps at 1."""
    got = holm_adjusted({"a": 0.04, "b": 0.01, "c": 0.03, "d": 0.5})
    assert got == pytest.approx({"a": 0.09, "b": 0.04, "c": 0.09, "d": 0.5}, rel=1e-12)
    assert holm_adjusted({"a": 0.4, "b": 0.3}) == pytest.approx({"a": 0.6, "b": 0.6})
    assert holm_adjusted({"a": 0.9, "b": 0.8}) == {"a": 1.0, "b": 1.0}


# --- the seed's printed numbers ---------------------------------------------------------------------------------------

def test_seed_table1_matches_seed_text():
    """SEED_TABLE1 holds Table I of the seed as printed (mean +- SD %, four columns, three algorithms)."""
    text = _seed_text()
    for algorithm, label in SEED_ROWS.items():
        line = next(ln for ln in text.splitlines() if ln.startswith(label))
        cells = re.findall(r"(-?\d+(?:\.\d+)?)\s*±\s*(\d+(?:\.\d+)?)\s*%", line)
        assert len(cells) == 4, line
        for col, (mean, sd) in zip(COLUMNS, cells, strict=True):
            assert SEED_TABLE1[algorithm][col] == pytest.approx((float(mean) / 100, float(sd) / 100), abs=1e-12)
    assert set(SEED_TABLE1) == set(ALGORITHMS)


def test_seed_wilcoxon_threshold_and_trial_counts_match_seed_text():
    """The seed prints p > 0.14 for inverse vs direct and 10/7 desired trajectories (first two / third algorithm)."""
    text = _seed_text()
    p = re.search(r"p\s*>\s*(\d*\.\d+)", text)
    assert p is not None and float(p.group(1)) == SEED_WILCOXON_P_MIN
    counts = re.search(r"ADAPTATION TO (\d+)/(\d+) DIFFERENT DESIRED TRAJECTORIES", text)
    assert counts is not None
    first_two, third = int(counts.group(1)), int(counts.group(2))
    assert TRIALS_PER_ALGORITHM == {"inverse": first_two, "direct": first_two, "impedance": third}


# --- the protocol --------------------------------------------------------------------------------------------------

def test_desired_trajectories():
    """The first desired gait is Fig. 5's; all are distinct valid eq.-(5) parameters inside the default bounds."""
    assert DESIRED_TRAJECTORIES[0] == {"a1": 1.05, "c1": 1.0, "d1": -4.0, "a2": 0.95, "c2": 1.0, "d2": -4.0}
    assert len(DESIRED_TRAJECTORIES) >= max(TRIALS_PER_ALGORITHM.values())
    assert len({tuple(sorted(d.items())) for d in DESIRED_TRAJECTORIES}) == len(DESIRED_TRAJECTORIES)
    lower, upper = ParameterBounds().arrays()
    for desired in DESIRED_TRAJECTORIES:
        assert set(desired) == set(PARAM_NAMES)
        p = TrajectoryParams.from_degrees(**desired)
        walked = p.coupled().pack()  # what the patient walks (one period)
        for x in (p.pack(), walked):
            assert np.all((x >= lower) & (x <= upper)), desired
        assert walked[1] == walked[4]


@pytest.mark.parametrize("configuration", CONFIGURATIONS)
def test_trial_config_follows_configuration(configuration):
    """A Table I trial walks 100 strides of 2 s, patient active from stride 30; the seed method uses the seed's
    estimator and steepest descent, cogait its defaults."""
    config = trial_config("inverse", DESIRED_TRAJECTORIES[1], configuration, seed=5)
    assert config.strides == 100 and config.stride_period_s == 2.0 and config.patient.onset_stride == 30
    assert config.seed == 5
    assert config.patient.desired == TrajectoryParams.from_degrees(**DESIRED_TRAJECTORIES[1])
    settings = config.adaptation_settings()
    if configuration in ("seed_method", "seed_protocol"):
        assert config.estimator == "double_moving_average" and settings.optimiser == "steepest_descent"
        assert settings.iterations == 10 and settings.step_decay == 0.8  # K = 10, q = 0.8 (eqs. 8-9)
    else:
        assert config.estimator == "compensated_baseline" and settings.optimiser == "levenberg_marquardt"


# --- the JSON contract ---------------------------------------------------------------------------------------------

def _synthetic_report() -> Table1Report:
    rng = np.random.default_rng(2)
    rows = {conf: {alg: _rows(rng, n, shift=0.05 * i) for i, (alg, n) in enumerate(TRIALS_PER_ALGORITHM.items())}
            for conf in CONFIGURATIONS}
    return Table1Report(rows=rows, seed=4)


def test_table1_report_contract():
    """to_dict has, per algorithm, the four columns as {mean, sd} equal to numpy's, and a numeric wilcoxon_p (the
    smallest column p); it is strict JSON."""
    report = _synthetic_report()
    out = report.to_dict()
    for alg in ("inverse", "direct", "impedance"):
        assert set(out[alg]) == set(COLUMNS)
        for col in COLUMNS:
            x = np.array([r[col] for r in report.rows["cogait"][alg]])
            assert set(out[alg][col]) == {"mean", "sd", "values"}
            assert out[alg][col]["values"] == x.tolist()
            assert out[alg][col]["mean"] == pytest.approx(x.mean(), rel=1e-12)
            assert out[alg][col]["sd"] == pytest.approx(x.std(ddof=1), rel=1e-12)
    assert isinstance(out["wilcoxon_p"], float) and 0.0 < out["wilcoxon_p"] <= 1.0
    assert out["wilcoxon_p"] == min(out["wilcoxon_p_by_column"].values())
    assert out["seed_method"]["inverse"].keys() == out["inverse"].keys()
    assert out["seed_table1"]["direct"]["hip_error_change"] == {"mean": -0.612, "sd": 0.148}
    assert out["protocol"]["trials"] == TRIALS_PER_ALGORITHM and out["protocol"]["seed"] == 4
    json.dumps(out, allow_nan=False)  # strict JSON


def test_format_table_prints_seed_numbers():
    """format_table prints the seed's rows as the paper does (e.g. -41.1±24.9 %) beside cogait's."""
    text = _synthetic_report().format_table()
    assert "-41.1±24.9%" in text and "-61.2±14.8%" in text and "-48.5± 8.8%" in text
    assert text.count("seed (paper)") == 3


def test_cogait_configuration_meets_the_issue_goals():
    """On the Table I protocol cogait's three laws reach the issue's goals: mean error change <= -80 % (hip),
    <= -60 % (knee), interaction-torque change <= -70 % (hip and knee)."""
    from cogait.sim.reproduce import reproduce_jezernik2004

    block = reproduce_jezernik2004(configurations=("cogait",)).block("cogait")
    for algorithm in ("inverse", "direct", "impedance"):
        assert block[algorithm]["hip_error_change"]["mean"] <= -0.80, algorithm
        assert block[algorithm]["knee_error_change"]["mean"] <= -0.60, algorithm
        assert block[algorithm]["hip_torque_change"]["mean"] <= -0.70, algorithm
        assert block[algorithm]["knee_torque_change"]["mean"] <= -0.70, algorithm


@pytest.mark.parametrize("coupling", ["joint", "brace"])
@pytest.mark.parametrize("configuration", ["seed_method", "seed_protocol"])
def test_seed_direct_law_converges_as_printed(configuration, coupling):
    """The seed's direct law (eq. 12's minus, eq. 6 for d, its w) lowers the mean hip and knee error on Table I's ten
    gaits, closed loop and open loop, with either coupling; with joint springs no trial's error grows by more than
    5 % (the rule that chose w)."""
    import dataclasses

    from cogait.devices.lokomat.open_loop import simulate_open_loop
    from cogait.devices.lokomat.simulate import simulate

    run = simulate_open_loop if configuration == "seed_protocol" else simulate
    errors = []
    for i, desired in enumerate(DESIRED_TRAJECTORIES):
        config = trial_config("direct", desired, configuration, i)
        config = dataclasses.replace(config, patient=dataclasses.replace(config.patient, coupling=coupling))
        metrics = run(config).metrics
        errors.append([metrics["hip_error_change"], metrics["knee_error_change"]])
    errors = np.array(errors)
    assert np.all(errors.mean(axis=0) < -0.05), errors.mean(axis=0)
    if coupling == "joint":
        assert np.all(errors.mean(axis=0) < -0.2) and np.all(errors < 0.05)


def test_cogait_with_the_patient_at_the_braces():
    """With the patient pushing at the braces cogait's three laws still meet the torque goals (<= -70 %) and lower
    both errors by at least half their goals (README: the braces leave a direction the patient barely pushes along)."""
    from cogait.sim.reproduce import reproduce_jezernik2004

    block = reproduce_jezernik2004(configurations=("cogait_brace",)).block("cogait_brace")
    for algorithm in ("inverse", "direct", "impedance"):
        assert block[algorithm]["hip_torque_change"]["mean"] <= -0.70, algorithm
        assert block[algorithm]["knee_torque_change"]["mean"] <= -0.70, algorithm
        assert block[algorithm]["hip_error_change"]["mean"] <= -0.40, algorithm
        assert block[algorithm]["knee_error_change"]["mean"] <= -0.30, algorithm
