"""The parameter table: the shipped YAML lists every parameter and its default; bad values fail."""

from pathlib import Path

import pytest
import yaml

from sim_bridge.errors import SimulatorConfigurationError
from sim_bridge.parameters import PARAMETER_TABLE, validate

YAML = Path(__file__).resolve().parents[2] / "sim_bridge" / "config" / "sim_bridge.yaml"


def test_yaml_lists_every_parameter_with_its_default():
    values = yaml.safe_load(YAML.read_text())["sim_bridge"]["ros__parameters"]
    assert set(values) == set(PARAMETER_TABLE)
    for name, value in values.items():
        assert value == pytest.approx(PARAMETER_TABLE[name].default), name
    validate(values)


@pytest.mark.parametrize(("name", "value", "message"), [
    ("noise.encoder_std", -1.0, r"noise\.encoder_std'.*range \[0\.0, 0\.1\]"),
    ("control_rate", 300.0, r"control_rate'.*does not divide physics_rate"),
    ("mode", "fast", r"'mode'.*one of lockstep, realtime"),
    ("actuation_delay", 1.5, r"actuation_delay'.*expected range \[0, 10\]"),
    ("initial_posture.positions", [0.1], r"initial_posture\.positions'.*1 values for 12"),
    ("no.such", 1, r"'no\.such'.*unknown"),
])
def test_bad_values_name_the_parameter_and_its_range(name, value, message):
    with pytest.raises(SimulatorConfigurationError, match=message):
        validate({name: value})


def test_integers_are_accepted_for_floats():
    assert validate({"servo.legs.kp": 1500})["servo.legs.kp"] == 1500.0
