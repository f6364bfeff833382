"""The second robot (Unitree G1 from example-robot-data), loaded once per session."""

from pathlib import Path

import pytest

from controller_pkg.robot_model import RobotModel
from controller_pkg.robot_params import load_robot_params

ROOT = Path(__file__).resolve().parents[2]
G1_FILE = ROOT / "robots" / "g1.yaml"


def robot_from_params(section: dict) -> RobotModel:
    """The RobotModel a node section of a robot file describes."""
    robot = section["robot"]
    ref = robot.get("reference_posture") or {}
    return RobotModel.from_parameters(
        robot["urdf_path"], [d for d in robot.get("package_dirs", []) if d],
        [j for j in robot.get("locked_joints", []) if j],
        dict(zip(ref.get("joints", []), ref.get("positions", []), strict=True)) or None,
        imu_frame=robot["imu_frame"])


@pytest.fixture(scope="session")
def g1_params():
    return load_robot_params(G1_FILE)


@pytest.fixture(scope="session")
def g1(g1_params):
    return robot_from_params(g1_params.controller)
