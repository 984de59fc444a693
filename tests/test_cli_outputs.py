"""What cogait writes and says: provenance in every JSON, --dump-config, outputs checked before the run, notes
for unreachable wishes and failed trials, and the defects a new user met (each with its test)."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from cogait import __version__
from cogait.cli import scenario
from cogait.cli.main import main
from cogait.devices.lokomat.config import LokomatConfig

ROOT = Path(__file__).resolve().parents[1]


def run_cli(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as stop:
        return 0 if stop.code is None else stop.code


def short(*extra: str) -> list[str]:
    return ["lokomat", "simulate", "--strides", "35", *extra]


# --- provenance --------------------------------------------------------------------------------------------------

def test_simulate_json_carries_version_commit_and_the_config_it_ran(tmp_path, capsys):
    """The JSON has cogait_version, git_commit (this checkout's HEAD) and config, which read back as a scenario gives
    the config that ran; and diagnostics."""
    out = tmp_path / "o.json"
    assert run_cli(short("--algorithm", "direct", "--coupling", "brace", "--json", str(out))) == 0
    data = json.loads(out.read_text())
    assert data["cogait_version"] == __version__
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode == 0:
        assert data["git_commit"].split("-")[0] == head.stdout.strip()
    config = scenario.lokomat_config(data["config"])
    assert config.algorithm == "direct" and config.strides == 35 and config.patient.coupling == "brace"
    assert config.to_mapping() == data["config"]
    assert {"drive_saturation", "tracking_error_deg", "params_at_bound", "runaway", "notes"} <= set(
        data["diagnostics"])


def test_fields_that_do_not_apply_are_left_out():
    """An impedance run's config and metrics have no torque model, acceleration model or position gains; a joint-
    coupled patient has no brace springs; steepest descent has no LM damping."""
    mapping = LokomatConfig(algorithm="impedance").to_mapping()
    assert "torque_model" not in mapping["adaptation"] and "acceleration_model" not in mapping["adaptation"]
    assert "position_gains" not in mapping and "impedance_gains" in mapping
    assert not any("brace" in key for key in mapping["patient"])
    assert "length_m" not in mapping["hardware"]["orthosis"]["thigh"]
    inverse = LokomatConfig(algorithm="inverse").to_mapping()
    assert "acceleration_model" not in inverse["adaptation"] and "impedance_gains" not in inverse
    none = LokomatConfig(algorithm="none").to_mapping()
    assert "adaptation" not in none and "estimator_window" not in none  # the estimate is still shown (Fig. 5)


def test_impedance_metrics_report_no_torque_model(tmp_path, capsys):
    """The metrics of an impedance run name no torque or acceleration model (they do not apply to it)."""
    out = tmp_path / "i.json"
    assert run_cli(short("--algorithm", "impedance", "--json", str(out))) == 0
    data = json.loads(out.read_text())
    assert "torque_model" not in data and "acceleration_model" not in data and data["extent_w"] == 0.6


def test_dump_config_prints_toml_that_runs_the_same_trial(tmp_path, capsys):
    """--dump-config prints TOML and exits without running; run with --config it gives the trial of the options."""
    argv = short("--algorithm", "inverse", "--patient", "d1=-4", "--set", "patient.knee_stiffness_nm_per_rad=120")
    assert run_cli([*argv, "--dump-config"]) == 0
    text = capsys.readouterr().out
    data = tomllib.loads(text)
    assert data["patient"]["knee_stiffness_nm_per_rad"] == 120.0 and data["patient"]["desired"]["d1"] == -4.0
    path = tmp_path / "s.toml"
    path.write_text(text)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert run_cli([*argv, "--json", str(a)]) == 0
    assert run_cli(["lokomat", "simulate", "--config", str(path), "--json", str(b)]) == 0
    ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
    assert ja["config"] == jb["config"]
    assert ja["hip_error_change"] == jb["hip_error_change"] and ja["final_params"] == jb["final_params"]


def test_demo_and_reproduce_dump_their_config(capsys):
    """demo and reproduce take --dump-config too: TOML, nothing run."""
    assert run_cli(["demo", "--dump-config"]) == 0
    assert tomllib.loads(capsys.readouterr().out)["algorithm"] == "impedance"
    assert run_cli(["reproduce", "jezernik2004", "--dump-config"]) == 0
    trials = tomllib.loads(capsys.readouterr().out)["trials"]
    assert trials["seed_protocol"]["direct"]["patient"]["coupling"] == "brace"
    assert trials["cogait"]["inverse"]["patient"]["coupling"] == "joint"


# --- outputs checked before the run ------------------------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    short("--json", "/proc/x.json"),
    short("--figures", "/proc/figs"),
    short("--json", "OUT/o.json", "--figures", "/proc/figs"),
    ["demo", "--out", "/proc/x"],
], ids=["json", "figures", "json_and_figures", "demo"])
def test_unwritable_outputs_are_refused_before_the_run(argv, tmp_path, capsys, monkeypatch):
    """An output that cannot be written is exit 2 before any work, names the user's path, and nothing is written."""
    if not Path("/proc").is_dir():
        pytest.skip("needs /proc")
    monkeypatch.chdir(tmp_path)
    rc = run_cli(argv)
    captured = capsys.readouterr()
    assert rc == 2
    assert "/proc/" in captured.err and ".tmp" not in captured.err
    assert "error to desired" not in captured.out  # no trial ran
    assert list(tmp_path.iterdir()) == []


def test_json_to_stdout(tmp_path, capsys):
    """--json - writes the JSON to standard output (the summary to stderr) and no file named '-'."""
    monkey_cwd = tmp_path
    rc = subprocess.run([sys.executable, "-m", "cogait.cli.main", *short("--json", "-")], capture_output=True,
                        text=True, cwd=monkey_cwd)
    assert rc.returncode == 0, rc.stderr
    assert json.loads(rc.stdout)["strides"] == 35
    assert "error to desired" in rc.stderr
    assert not (tmp_path / "-").exists()


def test_demo_into_a_closed_pipe_still_writes_its_figures(tmp_path):
    """`cogait demo | head -1`: the broken pipe stops the printing, not the work; the figures and JSON are written."""
    command = f"{sys.executable} -m cogait.cli.main demo --out {tmp_path} | head -1"
    done = subprocess.run(["bash", "-o", "pipefail", "-c", command], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert len(done.stdout.splitlines()) == 1 and "Traceback" not in done.stderr
    assert {p.name for p in tmp_path.iterdir()} >= {"demo.json", "demo_fig5.png", "demo_fig6.png", "demo_fig7.png"}


# --- defects a new user met ----------------------------------------------------------------------------------------

def test_memory_the_record_would_need_is_refused_before_the_run(monkeypatch):
    """A record that would not fit in memory is a ConfigError on record_every before the run, not a traceback."""
    from cogait.devices.lokomat import trial as trial_module
    from cogait.devices.lokomat.simulate import simulate
    from cogait.errors import ConfigError

    monkeypatch.setattr(trial_module, "_physical_memory_bytes", lambda: 2**30)  # a 1 GiB machine
    with pytest.raises(ConfigError) as info:
        simulate(LokomatConfig(strides=100_000, record_every=1))
    assert info.value.field == "record_every" and "GiB" in info.value.allowed


def test_the_cli_keeps_no_record_so_long_trials_need_little_memory(tmp_path, capsys, monkeypatch):
    """The CLI needs no time series (metrics and figures are per stride), so it runs without one: a trial the record
    of which would exceed the machine still runs."""
    from cogait.devices.lokomat import trial as trial_module

    monkeypatch.setattr(trial_module, "_physical_memory_bytes", lambda: 2**20)  # even a 1 MiB machine
    out = tmp_path / "o.json"
    assert run_cli(short("--set", "record_every=1", "--json", str(out))) == 0, capsys.readouterr().err
    assert json.loads(out.read_text())["strides"] == 35


def test_orthosis_lengths_are_refused():
    """Setting the orthosis's segment length is refused (it is adjusted to the patient's), not silently ignored."""
    from cogait.errors import ConfigError

    with pytest.raises(ConfigError) as info:
        scenario.lokomat_config(scenario.apply_overrides({}, ["hardware.orthosis.thigh.length_m=100"]))
    assert info.value.field == "hardware.orthosis.thigh.length_m" and "patient" in info.value.allowed


@pytest.mark.parametrize(("wish", "bound"), [("a1=1.4", "1.3"), ("c1=0.5", "0.8"), ("d2=14,a2=1.3", "range")])
def test_unreachable_wishes_get_a_note(wish, bound, tmp_path, capsys):
    """A desired gait beyond the therapist's bounds (box or range of motion) gets a note before the run."""
    assert run_cli(short("--patient", wish, "--json", str(tmp_path / "w.json"))) == 0
    err = capsys.readouterr().err
    assert "cogait: note: the patient" in err and bound in err and "adaptation.bounds." in err


@pytest.mark.parametrize("overrides", [
    ["hardware.hip_drive.motor.current_limit_a=1e-6"],
    ["position_gains.hip_kp_a_per_rad=0", "position_gains.hip_kd_a_s_per_rad=0"],
    ["patient.knee_stiffness_nm_per_rad=1e5"]], ids=["current_limit", "no_hip_gains", "stiff_patient"])
def test_nonsense_runs_are_diagnosed(overrides, tmp_path, capsys):
    """A saturated drive, a hip without position gains or an absurdly stiff patient: the run says it ran away (JSON
    diagnostics and a note) instead of passing for a result."""
    out = tmp_path / "n.json"
    sets = [x for o in overrides for x in ("--set", o)]
    rc = run_cli(short("--algorithm", "inverse", "--patient", "a1=1.05,d1=-4", *sets, "--json", str(out)))
    err = capsys.readouterr().err
    assert rc == 0, err
    diagnostics = json.loads(out.read_text())["diagnostics"]
    assert diagnostics["runaway"] and "ran away" in err


def test_a_soft_position_loop_gets_a_note(tmp_path, capsys):
    """Without the hip's position gain (its damping kept) the hip tracks its reference loosely: a note says so."""
    assert run_cli(short("--algorithm", "inverse", "--set", "position_gains.hip_kp_a_per_rad=0", "--json",
                         str(tmp_path / "s.json"))) == 0
    assert "hip tracks its reference to" in capsys.readouterr().err


def test_a_good_run_has_quiet_diagnostics(tmp_path, capsys):
    """The default trial saturates nothing, holds no parameter at a bound and does not run away."""
    out = tmp_path / "g.json"
    assert run_cli(short("--patient", "a1=1.05,d1=-4", "--json", str(out))) == 0
    diagnostics = json.loads(out.read_text())["diagnostics"]
    assert diagnostics["drive_saturation"] == {"hip": 0.0, "knee": 0.0}
    assert diagnostics["params_at_bound"] == {} and not diagnostics["runaway"] and diagnostics["notes"] == []
    assert diagnostics["tracking_error_deg"]["hip"] < 1.0


@pytest.mark.parametrize(("argv", "field"), [(short("--patient", "d1=1_0"), "d1"), (short("--strides", "1_000"),
                                                                                      "--strides"),
                                             (short("--extent", "1_0"), "--extent")])
def test_digit_groups_are_not_numbers_here(argv, field, capsys):
    """'1_0' and '1_000' are refused (exit 2), not read as 10 and 1000 as Python's int() and float() would."""
    assert run_cli(argv) == 2
    err = capsys.readouterr().err
    assert field in err and "1_0" in err


@pytest.mark.parametrize("argv", [[], ["lokomat"], ["reproduce"]])
def test_a_missing_command_points_to_help(argv, capsys):
    """Bare cogait (or a device without its verb) says what is missing and where the help is."""
    assert run_cli(argv) == 2
    err = capsys.readouterr().err
    assert "--help" in err and len(err.strip().splitlines()) == 1


def test_an_unknown_key_is_named_once(capsys):
    """An unknown --set key says 'no such field' instead of repeating the key as its value."""
    assert run_cli(short("--set", "foo=1")) == 2
    err = capsys.readouterr().err
    assert "foo: no such field; allowed: one of algorithm" in err and "got 'foo'" not in err


def test_unknown_desired_key_and_moved_field_are_named_once():
    """An unknown key under patient.desired and a field that moved (noise.velocity_filter_hz) say so plainly."""
    from cogait.errors import ConfigError

    with pytest.raises(ConfigError) as info:
        scenario.lokomat_config({"patient": {"desired": {"x9": 1.0}}})
    assert str(info.value).startswith("patient.desired.x9: no such field; allowed: one of a1")
    with pytest.raises(ConfigError) as info:
        scenario.lokomat_config({"noise": {"velocity_filter_hz": 30.0}})
    assert "velocity_filter_hz (the controller's, at the top level)" in str(info.value)
    assert scenario.lokomat_config({"velocity_filter_hz": 30.0}).device.velocity_filter_hz == 30.0


def test_every_config_reads_back_from_its_mapping():
    """to_mapping() read back as a scenario gives the same mapping, for each law, coupling and estimator."""
    for config in (LokomatConfig(algorithm="none", estimator="double_moving_average", baseline_strides=29),
                   LokomatConfig(algorithm="direct", estimator="double_moving_average"),
                   LokomatConfig(algorithm="impedance", controller="position"),
                   scenario.lokomat_config({"algorithm": "inverse", "patient": {"coupling": "brace"},
                                            "adaptation": {"optimiser": "steepest_descent"}})):
        mapping = config.to_mapping()
        assert scenario.lokomat_config(mapping).to_mapping() == mapping


def test_a_period_beyond_its_bounds_gets_one_note(tmp_path, capsys):
    """c1 = c2 = 0.7 (one walked period) gives one note, not one per joint."""
    assert run_cli(short("--patient", "c1=0.7,c2=0.7", "--json", str(tmp_path / "c.json"))) == 0
    err = capsys.readouterr().err
    assert err.count("the patient wants c") == 1
