"""Fixtures of the simulator tests: the robot description, loaded once per module."""

import pytest


@pytest.fixture(scope="module")
def robot():
    from controller_pkg.robot_model import RobotModel

    return RobotModel.jvrc1()


@pytest.fixture(scope="module")
def gains(robot):
    """Default per-joint (kp, kv, armature) from the node's parameter table."""
    from sim_bridge.parameters import simulator_config, validate

    config = simulator_config(validate({}), robot.joint_names)
    return config.kp, config.kv, config.armature
