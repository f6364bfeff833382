"""Link poses for /tf: every URDF link, as Pinocchio places it; quaternions of any rotation."""

import re

import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.robot_model import RobotModel
from controller_pkg.visualization import LinkPoses, RateDecimator
from controller_pkg.visualization.link_poses import quaternions_xyzw


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def test_one_pose_per_urdf_link_locked_fingers_included(robot):
    links = re.findall(r'<link\s+name="([^"]+)"', open(robot.urdf_path).read())
    names = LinkPoses(robot).names
    assert sorted(names) == sorted(links)
    assert "R_UTHUMB_S" in names  # a finger: its joint is locked out of the model


@pytest.mark.parametrize("seed", range(3))
def test_poses_equal_pinocchio_frame_placements(robot, seed):
    rng = np.random.default_rng(seed)
    quat = rng.standard_normal(4)
    q = np.concatenate([rng.uniform(-1, 1, 3), quat / np.linalg.norm(quat),
                        rng.uniform(robot.limits.q_min, robot.limits.q_max)])
    poses = LinkPoses(robot).at(q)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    for k, name in enumerate(LinkPoses(robot).names):
        M = data.oMf[robot.frame_id(name)]
        np.testing.assert_allclose(poses.positions[k], M.translation, atol=1e-12)
        x, y, z, w = poses.orientations[k]
        R = pin.Quaternion(w, x, y, z).toRotationMatrix()
        np.testing.assert_allclose(R, M.rotation, atol=1e-12)


def test_quaternions_of_half_turns_and_random_rotations():
    rng = np.random.default_rng(1)
    R = [np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1]), np.eye(3),
         pin.AngleAxis(np.pi, np.array([1.0, 1.0, 0.0]) / np.sqrt(2)).toRotationMatrix()]
    R += [pin.Quaternion(*(v / np.linalg.norm(v))).toRotationMatrix()
          for v in rng.standard_normal((50, 4))]
    Q = quaternions_xyzw(np.array(R))
    np.testing.assert_allclose(np.linalg.norm(Q, axis=1), 1.0, atol=1e-15)
    assert np.all(Q[:, 3] >= 0)
    for q, expected in zip(Q, R, strict=True):
        x, y, z, w = q
        np.testing.assert_allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), expected,
                                   atol=1e-12)


def test_rate_decimator_publishes_on_the_stamp_grid():
    period = 5_000_000  # 200 Hz states
    dec = RateDecimator(50.0)
    due = [t for t in range(1_000_000_000, 2_000_000_000, period) if dec.due(t)]
    assert len(due) == 50
    assert all(t % 20_000_000 == 0 for t in due)
    assert dec.due(1_000_000_000)  # time went back (a reset): publishes again at once
    assert not RateDecimator(0.0).due(0)


def test_simulator_link_poses_are_the_current_true_state(robot):
    """The simulator's /tf poses (MuJoCo bodies) equal Pinocchio's at its true configuration."""
    from sim_bridge.parameters import simulator_config, validate
    from sim_bridge.simulator import Simulator

    # no command tolerance: this test moves the arm 0.5 rad in one command (rate-limited)
    sim = Simulator(robot, simulator_config(validate({"command.tolerance": 0.0}),
                                            robot.joint_names))
    q_cmd = robot.q_reference[7:].copy()
    q_cmd[robot.joint_index("R_SHOULDER_P")] -= 0.5  # the arm moves: stale poses would show
    links = LinkPoses(robot)
    for _ in range(10):
        sim.set_command(q_cmd)
        sim.advance()
    poses = links.compose(*sim.joint_frame_poses())
    gt = sim.ground_truth()
    q = np.concatenate([gt.base_position, gt.base_orientation_xyzw, gt.position])
    expected = links.at(q)
    np.testing.assert_allclose(poses.positions, expected.positions, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", poses.orientations,
                                                expected.orientations)), 1.0, atol=1e-9)
