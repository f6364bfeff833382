"""Task Jacobians and drifts against finite differences; PD law; validation."""

import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.errors import TaskDefinitionError
from controller_pkg.kinematics import make_kinematics
from controller_pkg.robot_model import RobotModel
from controller_pkg.tasks import (
    ComTask,
    FrameOrientationTask,
    FramePositionTask,
    PostureTask,
    joint_weights,
)

EPS = 1e-6


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


@pytest.fixture(scope="module")
def state(robot):
    rng = np.random.default_rng(3)
    q = pin.integrate(robot.model, robot.q_reference, rng.normal(0, 0.2, robot.nv))
    v = rng.normal(0, 0.7, robot.nv)
    return q, v


def quantity(task, robot, q):
    """The task's quantity at q (position, rotation or CoM)."""
    kin = make_kinematics(robot, q, np.zeros(robot.nv))
    if isinstance(task, FramePositionTask):
        return kin.data.oMf[task.frame_id].translation.copy()
    if isinstance(task, FrameOrientationTask):
        return kin.data.oMf[task.frame_id].rotation.copy()
    return kin.data.com[0][task.axes].copy()


def rate(task, robot, q, v):
    """J v at q, from the task itself."""
    J, *_ = task.evaluate(robot, make_kinematics(robot, q, v))
    return J @ v


@pytest.mark.parametrize("make", [
    lambda r: FramePositionTask("p", r, "r_wrist", target=[0.2, -0.3, 0.1]),
    lambda r: FrameOrientationTask("o", r, "l_wrist", target=[0, 0, 0, 1]),
    lambda r: ComTask("c", r, target=[0.0, 0.0, 0.0]),
    lambda r: ComTask("cxy", r, target=[0.0, 0.0, 0.0], axes=(0, 1)),
])
def test_jacobian_and_drift_match_finite_differences(robot, state, make):
    task = make(robot)
    q, v = state
    qp, qm = pin.integrate(robot.model, q, v * EPS), pin.integrate(robot.model, q, -v * EPS)
    J, drift, e, ed = task.evaluate(robot, make_kinematics(robot, q, v))
    if isinstance(task, FrameOrientationTask):
        Rp, Rm = quantity(task, robot, qp), quantity(task, robot, qm)
        fd = pin.log3(Rp @ Rm.T) / (2 * EPS)  # world angular velocity
    else:
        fd = (quantity(task, robot, qp) - quantity(task, robot, qm)) / (2 * EPS)
    np.testing.assert_allclose(J @ v, fd, atol=1e-6)
    np.testing.assert_allclose(ed, J @ v)
    # drift = d/dt (J v) along the trajectory with vdot = 0
    fd_drift = (rate(task, robot, qp, v) - rate(task, robot, qm, v)) / (2 * EPS)
    np.testing.assert_allclose(drift, fd_drift, atol=1e-4)


def test_pd_law_and_targets(robot):
    task = FramePositionTask("p", robot, "r_wrist", kp=40.0, weight=3.0)
    kin = make_kinematics(robot, robot.q_reference, np.zeros(robot.nv))
    task.reset(robot, kin)  # no target: hold the current position
    terms = task.terms(robot, kin)
    np.testing.assert_allclose(terms.error, 0.0, atol=1e-12)
    task.set_target(task.target + [0.1, 0.0, 0.0])
    terms = task.terms(robot, kin)
    np.testing.assert_allclose(terms.desired, [4.0, 0.0, 0.0], atol=1e-9)  # -P e, ed = 0
    np.testing.assert_allclose(task.kd, 2 * np.sqrt(40.0))
    np.testing.assert_allclose(terms.weight, 3.0)


def test_max_error_saturates_the_pull_of_a_far_target(robot):
    task = FramePositionTask("p", robot, "r_wrist", kp=50.0)
    kin = make_kinematics(robot, robot.q_reference, np.zeros(robot.nv))
    task.reset(robot, kin)
    task.set_max_error(0.05)
    here = task.target.copy()
    task.set_target(here + [0.03, 0.0, 0.04])  # |e| = 0.05: at the saturation, unchanged
    np.testing.assert_allclose(task.terms(robot, kin).desired, [1.5, 0.0, 2.0], atol=1e-9)
    task.set_target(here + [0.6, 0.0, 0.8])  # 1 m away: pulled as from 5 cm, same direction
    terms = task.terms(robot, kin)
    np.testing.assert_allclose(terms.desired, [1.5, 0.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(terms.error, [-0.6, 0.0, -0.8], atol=1e-9)  # the true error
    task.set_max_error(None)
    np.testing.assert_allclose(task.terms(robot, kin).desired, [30.0, 0.0, 40.0], atol=1e-9)
    with pytest.raises(TaskDefinitionError):
        task.set_max_error(0.0)


def test_orientation_error_is_the_rotation_vector(robot):
    kin = make_kinematics(robot, robot.q_reference, np.zeros(robot.nv))
    task = FrameOrientationTask("o", robot, "r_wrist")
    R = kin.data.oMf[task.frame_id].rotation
    task.set_target(pin.exp3(np.array([0.0, 0.0, -0.2])) @ R)
    _, _, e, _ = task.evaluate(robot, kin)
    np.testing.assert_allclose(e, [0.0, 0.0, 0.2], atol=1e-9)


def test_posture_task_weights_and_selection(robot):
    w = joint_weights(robot, {"*_KNEE": 30.0, "WAIST_*": 30.0})
    task = PostureTask("posture", robot, kp=10.0, joint_weight=w, target={"L_KNEE": 1.0})
    kin = make_kinematics(robot, robot.q_reference, np.zeros(robot.nv))
    terms = task.terms(robot, kin)
    i = robot.joint_index("L_KNEE")
    assert terms.weight[i] == 30.0 and terms.weight[robot.joint_index("L_ELBOW_P")] == 1.0
    assert terms.desired[i] == pytest.approx(10.0 * (1.0 - 0.72))
    np.testing.assert_array_equal(terms.J[:, terms.selection], np.eye(robot.n_joints))


def test_task_validation_names_the_parameter(robot):
    with pytest.raises(TaskDefinitionError, match="p.kp"):
        FramePositionTask("p", robot, "r_wrist", kp=-1.0)
    with pytest.raises(TaskDefinitionError, match="p.target"):
        FramePositionTask("p", robot, "r_wrist", target=[0.0, 1.0])
    with pytest.raises(TaskDefinitionError, match="o.target"):
        FrameOrientationTask("o", robot, "r_wrist", target=[0, 0, 0, 2.0])
    with pytest.raises(TaskDefinitionError, match="joint_weights.NOPE"):
        joint_weights(robot, {"NOPE*": 1.0})
