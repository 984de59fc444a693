"""Scenario files (TOML) and --set overrides for the Lokomat trial (cogait.cli.scenario)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.cli import scenario
from cogait.cli.main import main
from cogait.devices.lokomat.config import LokomatConfig, default_adaptation
from cogait.devices.lokomat.scenario import SensorNoise
from cogait.errors import ConfigError
from cogait.patient.virtual_patient import VirtualPatient

TOML = """
algorithm = "inverse"
strides = 40
[patient]
hip_stiffness_nm_per_rad = 200.0
[patient.desired]
a1 = 1.05
d1 = -4.0
[adaptation]
extent_w = 0.1
[adaptation.bounds]
hip_d_deg = [-10.0, 10.0]
[hardware.hip_drive.motor]
current_limit_a = 8.0
"""


@pytest.fixture
def toml_file(tmp_path):
    path = tmp_path / "trial.toml"
    path.write_text(TOML)
    return path


def test_toml_fields_reach_the_config(toml_file):
    """Each field written in the file, nested tables included, is the field of the LokomatConfig built."""
    config = scenario.lokomat_config(scenario.read_toml(toml_file))
    assert config.algorithm == "inverse" and config.strides == 40
    assert config.patient.hip_stiffness_nm_per_rad == 200.0
    assert config.patient.desired == TrajectoryParams.from_degrees(a1=1.05, d1=-4.0)
    assert config.patient.desired.d1_rad == pytest.approx(math.radians(-4.0))
    assert config.hardware.hip_drive.motor.current_limit_a == 8.0
    assert config.hardware.hip_drive.linkage == LokomatConfig().hardware.hip_drive.linkage
    assert config.adaptation.bounds.hip_d_deg == (-10.0, 10.0)


def test_adaptation_table_starts_from_the_algorithm_default(toml_file):
    """An [adaptation] table changes only the fields it names; the others are the algorithm's defaults."""
    config = scenario.lokomat_config(scenario.read_toml(toml_file))
    expected = dataclasses.replace(default_adaptation("inverse"), extent_w=0.1,
                                   bounds=ParameterBounds(hip_d_deg=(-10.0, 10.0)))
    assert config.adaptation == expected


def test_overrides_come_last_and_parse_as_toml(toml_file):
    """--set values are TOML values (numbers, arrays) or plain strings, and win over the file."""
    data = scenario.apply_overrides(scenario.read_toml(toml_file),
                                    ["strides=50", "algorithm=direct", "adaptation.bounds.knee_a=[0.8, 1.2]",
                                     "noise.angle_sd_deg=0.1"])
    config = scenario.lokomat_config(data)
    assert config.strides == 50 and config.algorithm == "direct"
    assert config.adaptation.bounds.knee_a == (0.8, 1.2)
    assert config.noise == SensorNoise(angle_sd_deg=0.1)
    assert scenario.read_toml(toml_file)["strides"] == 40  # the file's mapping was not modified


@pytest.mark.parametrize(("data", "field"), [
    ({"bogus": 1}, "bogus"),
    ({"noise": {"angle_sd": 0.1}}, "noise.angle_sd"),
    ({"strides": 2.5}, "strides"),
    ({"strides": True}, "strides"),
    ({"patient": {"desired": {"x9": 1.0}}}, "patient.desired"),
    ({"patient": {"desired": {"d1": "abc"}}}, "patient.desired.d1"),
    ({"adaptation": {"bounds": {"hip_a": [0.7]}}}, "adaptation.bounds.hip_a"),
    ({"adaptation": {"bounds": {"hip_d_deg": [5.0, -5.0]}}}, "adaptation.bounds.hip_d_deg"),
    ({"adaptation": {"bounds": {"knee_c": [1.3, 1.3]}}}, "adaptation.bounds.knee_c"),
    ({"noise": 3}, "noise"),
])
def test_bad_fields_name_the_dotted_field(data, field):
    """Unknown keys and wrongly typed values are ConfigErrors whose field is the dotted scenario path."""
    with pytest.raises(ConfigError) as info:
        scenario.lokomat_config(data)
    assert info.value.field.startswith(field)
    assert ".bounds.bounds." not in info.value.field


@pytest.mark.parametrize("config", [
    LokomatConfig(),
    LokomatConfig(algorithm="direct", strides=60, seed=3, adaptation=default_adaptation("direct"),
                  patient=VirtualPatient(desired=TrajectoryParams.from_degrees(a1=0.9, c1=1.05, c2=1.05, d2=3.0),
                                         knee_damping_nm_s_per_rad=4.0),
                  noise=SensorNoise(force_sd_n=2.0)),
], ids=["default", "changed"])
def test_every_config_can_be_written_as_a_scenario(config):
    """to_mapping then lokomat_config gives back the same LokomatConfig (every field is writable)."""
    back = scenario.lokomat_config(scenario.to_mapping(config))
    np.testing.assert_allclose(back.patient.desired.pack(), config.patient.desired.pack(), rtol=1e-14)
    same_desired = dataclasses.replace(back.patient, desired=config.patient.desired)
    assert dataclasses.replace(back, patient=same_desired) == config


def test_cli_bad_scenario_file_is_one_line(tmp_path, capsys):
    """A malformed TOML file is one stderr line naming --config, exit code 2, no JSON written."""
    bad = tmp_path / "bad.toml"
    bad.write_text("strides = = 3\n")
    out = tmp_path / "out.json"
    code = main(["lokomat", "simulate", "--config", str(bad), "--json", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--config" in err[0]
    assert not out.exists()


def test_optional_none_round_trips_and_nested_errors_name_the_path():
    """An optional field set to None survives the round trip ("none"); a nested dataclass's own check
    names the dotted field."""
    settings = dataclasses.replace(default_adaptation("direct"), offset_extent_w=None)
    config = LokomatConfig(algorithm="direct", adaptation=settings)
    assert scenario.lokomat_config(scenario.to_mapping(config)).adaptation.offset_extent_w is None
    with pytest.raises(ConfigError) as info:
        scenario.lokomat_config({"patient": {"onset_stride": -1}})
    assert info.value.field == "patient.onset_stride"
