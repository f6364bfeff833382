"""A robot params file: what both nodes accept, and how a scenario merges over it."""

from pathlib import Path

import pytest
import yaml

from controller_pkg.config import CONFIG_KEYS, build_controller
from controller_pkg.errors import ConfigurationError
from controller_pkg.parameter_tree import flatten
from controller_pkg.robot_params import find_robot_file, load_robot_params, merged
from controller_pkg.scenario import load_scenario
from sim_bridge.parameters import load_robot, simulator_config, validate

ROOT = Path(__file__).resolve().parents[2]
G1_FILE = ROOT / "robots" / "g1.yaml"


def test_merge_keeps_the_robot_values_the_scenario_does_not_override():
    robot = {"robot": {"urdf_path": "a.urdf", "imu_frame": "imu"}, "tasks": {"posture": {
        "type": "posture", "joint_weights": {"*_knee": 30.0}}}, "servo": {"legs": [1, 2]}}
    scenario = {"robot": {"imu_frame": "other"}, "tasks": {"posture": {"kp": 5.0}},
                "servo": {"legs": [3]}}
    out = merged(robot, scenario)
    assert out["robot"] == {"urdf_path": "a.urdf", "imu_frame": "other"}
    assert out["tasks"]["posture"] == {"type": "posture", "joint_weights": {"*_knee": 30.0},
                                       "kp": 5.0}
    assert out["servo"]["legs"] == [3]  # lists are replaced, not merged
    assert robot["robot"]["imu_frame"] == "imu"  # inputs untouched


def test_robot_file_is_found_from_a_scenario_folder_and_missing_files_are_named(tmp_path):
    assert find_robot_file("robots/g1.yaml", ROOT / "scenarios" / "g1") == G1_FILE
    with pytest.raises(ConfigurationError, match="robot: robot params file 'robots/x.yaml'"):
        find_robot_file("robots/x.yaml", tmp_path)
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"sim_bridge": {"robot": {}}}))
    with pytest.raises(ConfigurationError, match="robot.sim_bridge"):
        load_robot_params(bad)
    bad.write_text(yaml.safe_dump({"simbridge": {"ros__parameters": {}}}))
    with pytest.raises(ConfigurationError, match="robot.simbridge: .*unknown node"):
        load_robot_params(bad)


def test_g1_sim_section_is_valid_sim_bridge_parameters(g1_params):
    values = validate(flatten(g1_params.sim))
    robot = load_robot(values)
    config = simulator_config(values, robot.joint_names)
    assert robot.n_joints == 29 and config.foot_joints == ("left_ankle_roll_joint",
                                                          "right_ankle_roll_joint")
    legs = [robot.joint_index(j) for j in ("left_knee_joint", "waist_roll_joint")]
    arms = [robot.joint_index(j) for j in ("left_elbow_joint", "right_wrist_yaw_joint")]
    assert all(config.kp[i] == 10000.0 for i in legs) and all(config.kp[i] == 2500.0
                                                              for i in arms)
    assert config.initial_posture["right_knee_joint"] == pytest.approx(0.42)


def test_g1_controller_section_builds_a_controller(g1, g1_params):
    section = {k: v for k, v in g1_params.controller.items() if k in CONFIG_KEYS}
    controller = build_controller(section, g1)
    assert [c.frame for c in controller.builder.contacts] == ["left_ankle_roll_link",
                                                             "right_ankle_roll_link"]


def test_a_scenario_runs_on_the_robot_of_its_robot_file():
    s = load_scenario(ROOT / "scenarios" / "g1" / "iva_collision.yaml")
    assert s.sim["robot"]["imu_frame"] == "imu_in_pelvis"
    assert s.controller["robot"]["urdf_path"].startswith("package://example-robot-data/")
    assert s.controller["tasks"]["posture"]["joint_weights"]["*_knee_joint"] == 30.0
    assert s.controller["tasks"]["com"]["type"] == "com"  # the scenario's own task
    assert "robot" not in s.to_dict()  # the resolved copy holds the merged values


def test_the_scenario_wins_over_its_robot_file(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({
        "name": "s", "duration": 1.0, "robot": str(G1_FILE),
        "sim": {"servo": {"legs": {"kp": 123.0}}},
        "controller": {"robot": {"locked_joints": ["left_wrist_yaw_joint"]}}}))
    s = load_scenario(path)
    assert s.sim["servo"]["legs"]["kp"] == 123.0
    assert s.sim["servo"]["legs"]["kv"] == 200.0  # the robot file's, kept
    assert s.controller["robot"]["locked_joints"] == ["left_wrist_yaw_joint"]
    assert s.controller["robot"]["imu_frame"] == "imu_in_pelvis"
