"""The command line: one-line errors with exit code 2 for bad input, the JSON contract, help, demo."""

from __future__ import annotations

import json
import math
import sys
import types

import pytest

from cogait.cli.main import main
from cogait.cli.parsing import parse_patient
from cogait.errors import ConfigError
from cogait.units import RAD_PER_DEG

CONTRACT_KEYS = {"hip_error_change", "knee_error_change", "hip_torque_change", "knee_torque_change",
                 "final_params", "strides", "simulated_s", "wall_s", "compile_s"}


def run_cli(argv: list[str]) -> int:
    """main(argv) as the console script sees it: its return value or its SystemExit code."""
    try:
        return main(argv)
    except SystemExit as stop:
        return 0 if stop.code is None else stop.code


def simulate_argv(json_path, *extra: str) -> list[str]:
    return ["lokomat", "simulate", "--strides", "35", "--json", str(json_path), *extra]


BAD_INPUT = [
    (["--algorithm", "foo"], "--algorithm"),
    (["--patient", "a1=abc"], "a1"),
    (["--patient", "x9=1"], "x9"),
    (["--patient", "a1"], "--patient"),
    (["--patient", "a1=1=2"], "--patient"),
    (["--patient", "a1=1,a1=2"], "a1"),
    (["--patient", "a1=1.05,,c1=1"], "--patient"),
    (["--patient", "a1=1.05,"], "--patient"),
    (["--patient", ""], "--patient"),
    (["--set", "adaptation.bounds.hip_range_deg=[0.0, 5.0]"], "adaptation.bounds.hip_range_deg"),
    (["--patient", "a1=5"], "a1"),
    (["--patient", "d1=45"], "d1"),
    (["--patient", "c1=0.1"], "c1"),
    (["--patient", "a2=nan"], "a2"),
    (["--patient", "d2=inf"], "d2"),
    (["--strides", "0"], "--strides"),
    (["--strides", "-3"], "--strides"),
    (["--strides", "1.5"], "--strides"),
    (["--strides", "nan"], "--strides"),
    (["--strides", "1000001"], "--strides"),
    (["--stride-period", "0"], "--stride-period"),
    (["--stride-period", "-2"], "--stride-period"),
    (["--stride-period", "nan"], "--stride-period"),
    (["--stride-period", "inf"], "--stride-period"),
    (["--stride-period", "0.3"], "--stride-period"),
    (["--extent", "nan"], "--extent"),
    (["--extent", "11"], "--extent"),
    (["--estimator", "psychic"], "--estimator"),
    (["--optimiser", "newton"], "--optimiser"),
    (["--seed", "-1"], "--seed"),
    (["--bogus", "1"], "--bogus"),
]


@pytest.mark.parametrize(("extra", "field"), BAD_INPUT, ids=[" ".join(a) for a, _ in BAD_INPUT])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(extra, field, tmp_path, capsys):
    """Each bad option value gives exit 2, one stderr line naming the field and what is allowed, no JSON."""
    out = tmp_path / "out.json"
    rc = run_cli(simulate_argv(out, *extra))
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert rc == 2
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("cogait: error: ")
    assert field in lines[0]
    assert "Traceback" not in captured.err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra", [["--algorithm", "foo"], ["--patient", "a1=5"], ["--strides", "0"]])
def test_bad_value_messages_say_got_and_allowed(extra, tmp_path, capsys):
    """A bad value's message quotes the value received and what is allowed."""
    assert run_cli(simulate_argv(tmp_path / "o.json", *extra)) == 2
    err = capsys.readouterr().err
    assert "got" in err and "allowed:" in err
    assert extra[1].split("=")[-1] in err


@pytest.mark.parametrize("argv", [[], ["lokomat"], ["lokomat", "fly"], ["fly"], ["reproduce", "nosuch"]])
def test_missing_or_unknown_command_is_one_line_exit_2(argv, capsys):
    """A missing or unknown command or verb gives exit 2 and one stderr line, no usage block."""
    rc = run_cli(argv)
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("cogait: error: ")


def test_simulate_help_exits_0(capsys):
    """`cogait lokomat simulate --help` prints usage with the contract options and exits 0."""
    assert run_cli(["lokomat", "simulate", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--algorithm", "--patient", "--strides", "--seed", "--json", "--estimator",
                   "--optimiser", "--extent", "--stride-period", "--figures"):
        assert option in out


def test_parse_patient_converts_degrees_and_keeps_nominal():
    """--patient d values are degrees (converted to rad) and omitted keys stay at 1, 1, 0."""
    p = parse_patient("a1=1.05, d1=-4")
    assert p.a1 == pytest.approx(1.05)
    assert p.d1_rad == pytest.approx(-4.0 * RAD_PER_DEG)
    assert (p.c1, p.a2, p.c2, p.d2_rad) == (1.0, 1.0, 1.0, 0.0)
    with pytest.raises(ConfigError) as info:
        parse_patient("x9=1")
    assert info.value.value == "x9"


def test_short_impedance_run_writes_contract_json_and_adapts(tmp_path, capsys):
    """A 35-stride impedance run toward d1 = -4 deg writes the contract keys and reduces the hip error."""
    out = tmp_path / "out.json"
    rc = run_cli(simulate_argv(out, "--algorithm", "impedance", "--patient", "d1=-4", "--seed", "0"))
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    metrics = json.loads(out.read_text())
    assert CONTRACT_KEYS <= set(metrics)
    assert metrics["strides"] == 35
    assert metrics["algorithm"] == "impedance"
    assert metrics["hip_error_change"] < 0.0
    assert metrics["final_params"]["d1"] < 0.0
    assert math.isclose(metrics["simulated_s"], 35 * 2.0, rel_tol=0.05)
    assert "error to desired" in captured.out and "real-time factor" in captured.out
    assert "%" in captured.out


def test_optimiser_and_extent_reach_the_trial(tmp_path, capsys):
    """--optimiser and --extent replace the algorithm's default adaptation settings."""
    out = tmp_path / "sd.json"
    rc = run_cli(simulate_argv(out, "--algorithm", "direct", "--optimiser", "steepest_descent",
                               "--extent", "0.8", "--estimator", "passive_baseline", "--patient", "d1=-4"))
    assert rc == 0, capsys.readouterr().err
    metrics = json.loads(out.read_text())
    assert metrics["optimiser"] == "steepest_descent"
    assert metrics["extent_w"] == pytest.approx(0.8)
    assert metrics["estimator"] == "passive_baseline"


def test_demo_writes_json_and_figures(tmp_path, capsys):
    """`cogait demo --out DIR` prints the summary and writes DIR/demo.json and three PNG figures."""
    rc = run_cli(["demo", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    metrics = json.loads((tmp_path / "demo.json").read_text())
    assert metrics["algorithm"] == "impedance" and metrics["strides"] == 100
    assert metrics["desired_params"]["d1"] == pytest.approx(-4.0)
    assert metrics["desired_params"]["a2"] == pytest.approx(0.95)
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == ["demo_fig5.png", "demo_fig6.png", "demo_fig7.png"]
    assert "impedance" in captured.out


class FakeReport:
    """Stands in for the reproduction report: format_table, to_dict, plot."""

    def format_table(self) -> str:
        return "TABLE I (fake)"

    def to_dict(self) -> dict:
        return {"table": [1, 2, 3]}

    def plot(self, out_dir):
        out_dir.mkdir(parents=True, exist_ok=True)
        path = out_dir / "fig.png"
        path.write_bytes(b"\x89PNG\r\n\x1a\n")
        return [path]


@pytest.fixture
def fake_reproduce(monkeypatch):
    calls = []

    def reproduce_jezernik2004(seed=0, progress=False):
        calls.append({"seed": seed, "progress": progress})
        return FakeReport()

    module = types.ModuleType("cogait.sim.reproduce")
    module.reproduce_jezernik2004 = reproduce_jezernik2004
    module.reproduce_config = lambda seed=0: {"paper": "fake", "seed": seed}
    monkeypatch.setitem(sys.modules, "cogait.sim.reproduce", module)
    return calls


def test_reproduce_prints_table_writes_json_and_figures(fake_reproduce, tmp_path, capsys):
    """`cogait reproduce jezernik2004` passes the seed, prints the table, writes JSON and figures."""
    out = tmp_path / "table1.json"
    figures = tmp_path / "figs"
    rc = run_cli(["reproduce", "jezernik2004", "--json", str(out), "--figures", str(figures),
                  "--seed", "3"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert fake_reproduce == [{"seed": 3, "progress": False}]  # stderr is not a TTY under capsys
    assert "TABLE I (fake)" in captured.out
    written = json.loads(out.read_text())
    assert written["table"] == [1, 2, 3] and written["config"] == {"paper": "fake", "seed": 3}
    assert set(written) == {"cogait_version", "git_commit", "config", "table"}
    assert (figures / "fig.png").exists()


def test_reproduce_bad_seed_is_one_line_and_runs_nothing(fake_reproduce, tmp_path, capsys):
    """A bad --seed for reproduce gives exit 2 and one line, before any work or file."""
    out = tmp_path / "table1.json"
    rc = run_cli(["reproduce", "jezernik2004", "--json", str(out), "--seed", "x"])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and "--seed" in err
    assert fake_reproduce == []
    assert not out.exists()


def test_surprising_but_valid_trials_get_notes(tmp_path, capsys):
    """Coupled desired periods, too few strides for a torque change and a desired gait equal to the initial one
    each get a note on stderr, and the run still succeeds."""
    rc = run_cli(["lokomat", "simulate", "--patient", "c1=0.95,c2=1.05", "--strides", "12", "--json",
                  str(tmp_path / "n.json")])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "c = 1 (their mean)" in err
    assert "torque changes are n/a" in err
    assert "error changes are n/a" in err
    assert (tmp_path / "n.json").exists()
    rc = run_cli(simulate_argv(tmp_path / "k.json", "--patient", "d2=5"))
    err = capsys.readouterr().err
    assert rc == 0 and "the hip error change is n/a" in err and "knee" not in err
    rc = run_cli(simulate_argv(tmp_path / "m.json", "--patient", "d1=-4,d2=-4"))
    assert rc == 0 and "note" not in capsys.readouterr().err
