"""The kinematic-inertial estimator on synthetic inputs, and the joint velocity filter."""

import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.contacts import JVRC1_SOLE_CENTER
from controller_pkg.errors import ConfigurationError, EstimationError
from controller_pkg.estimator import (
    Anchor,
    ImuReading,
    JointVelocityFilter,
    KinematicInertialEstimator,
)
from controller_pkg.robot_model import RobotModel

FEET = (("left_foot", "L_ANKLE_P_S"), ("right_foot", "R_ANKLE_P_S"))


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def estimator(robot, **kw):
    anchors = [Anchor(n, robot, f, JVRC1_SOLE_CENTER) for n, f in FEET]
    return KinematicInertialEstimator(robot, anchors, **kw)


def true_state(robot, *, yaw=0.4, roll=0.03, pitch=-0.05, position=(0.3, -0.2, 0.8), noise=0.05):
    rng = np.random.default_rng(1)
    q = robot.q_reference.copy()
    q[7:] += rng.normal(0, noise, robot.n_joints)
    R = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    q[:3] = position
    q[3:7] = pin.Quaternion(R).coeffs()
    return q


def anchor_poses(robot, est, q):
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    return {n: data.oMi[a.joint_id] * a.joint_to_anchor for n, a in est.anchors.items()}


def test_recovers_a_known_base_pose(robot):
    q = true_state(robot)
    for yaw_source in ("kinematics", "imu"):
        est = estimator(robot, yaw=yaw_source)
        # the feet were placed where the true kinematics put them; IMU from the true base
        for name, pose in anchor_poses(robot, est, q).items():
            est.set_anchor(name, pose)
        quat = q[3:7].copy()
        if yaw_source == "kinematics":  # a drifting IMU yaw must not matter
            R = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()
            quat = pin.Quaternion(pin.rpy.rpyToMatrix(0, 0, 0.3) @ R).coeffs()
        s = est.estimate(0.0, q[7:], ImuReading(quat, np.zeros(3)))
        np.testing.assert_allclose(s.q[:3], q[:3], atol=1e-9)
        np.testing.assert_allclose(np.abs(s.q[3:7] @ q[3:7]), 1.0, atol=1e-12)
        np.testing.assert_array_equal(s.q[7:], q[7:])


def test_initial_anchoring_puts_feet_on_the_ground(robot):
    est = estimator(robot, initial_base_xy=(0.1, 0.2))
    q = robot.q_reference.copy()
    s = est.estimate(0.0, q[7:], ImuReading([0, 0, 0, 1.0], np.zeros(3)))
    assert s.q[0] == pytest.approx(0.1) and s.q[1] == pytest.approx(0.2)
    heights = [p.translation[2] for p in anchor_poses(robot, est, s.q).values()]
    np.testing.assert_allclose(heights, 0.0, atol=1e-12)


@pytest.mark.parametrize("source", ["contact_jacobian", "gyro", "finite_difference"])
def test_base_velocity_keeps_the_feet_still(robot, source):
    """Joints move while the feet stay: the estimated base twist makes the feet's velocity 0.

    A symmetric squat (hip, knee and ankle pitch together) keeps both feet flat and still with a
    base that translates without rotating, so the true gyro is 0.
    """
    q0 = true_state(robot, noise=0.0)
    est = estimator(robot, base_velocity=source)
    for name, pose in anchor_poses(robot, est, q0).items():
        est.set_anchor(name, pose)
    dt = 0.001
    qd = np.zeros(robot.n_joints)
    for leg in ("L", "R"):
        qd[robot.joint_index(f"{leg}_HIP_P")] = -0.2
        qd[robot.joint_index(f"{leg}_KNEE")] = 0.4
        qd[robot.joint_index(f"{leg}_ANKLE_P")] = -0.2
    qj = q0[7:].copy()
    est.estimate(0.0, qj, ImuReading(q0[3:7], np.zeros(3)))
    s = None
    q_prev = q0
    for k in range(1, 4):
        qj = q0[7:] + qd * k * dt
        s1 = est.estimate(k * dt, qj, ImuReading(q_prev[3:7], np.zeros(3)))
        q_prev, s = s1.q, s1
    np.testing.assert_allclose(s.v[6:], qd, atol=1e-9)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, s.q, s.v)
    for a in est.anchors.values():
        foot = a.joint_to_anchor.actInv(data.v[a.joint_id]).vector
        np.testing.assert_allclose(foot, 0.0, atol=2e-3 if source == "finite_difference" else 1e-9)


def test_velocity_filter(robot):
    f = JointVelocityFilter(2)
    assert np.all(f.update(0.0, np.array([0.0, 1.0])) == 0.0)
    np.testing.assert_allclose(f.update(0.01, np.array([0.01, 1.0])), [1.0, 0.0])
    lp = JointVelocityFilter(1, cutoff_hz=10.0)
    lp.update(0.0, np.zeros(1))
    out = lp.update(0.01, np.array([0.01]))  # raw 1 rad/s, alpha = 0.01 / (0.01 + 1/(20 pi))
    assert out[0] == pytest.approx(0.01 / (0.01 + 1 / (20 * np.pi)))
    with pytest.raises(ConfigurationError, match="velocity_cutoff_hz"):
        JointVelocityFilter(1, cutoff_hz=-1.0)


def test_inputs_are_validated(robot):
    est = estimator(robot)
    qj = robot.q_reference[7:].copy()
    imu = ImuReading([0, 0, 0, 1.0], np.zeros(3))
    with pytest.raises(EstimationError, match="joint_positions"):
        est.estimate(0.0, qj[:-1], imu)
    bad = qj.copy()
    bad[3] = np.nan
    with pytest.raises(EstimationError, match="non-finite"):
        est.estimate(0.0, bad, imu)
    with pytest.raises(EstimationError, match="quaternion"):
        est.estimate(0.0, qj, ImuReading([0, 0, 0, 3.0], np.zeros(3)))
    with pytest.raises(EstimationError, match="gyro"):
        est.estimate(0.0, qj, ImuReading([0, 0, 0, 1.0], [np.inf, 0, 0]))
    est.estimate(0.0, qj, imu)
    with pytest.raises(EstimationError, match="time"):
        est.estimate(0.0, qj, imu)  # same time again: no finite difference
    est.set_contacts([])
    with pytest.raises(EstimationError, match="no anchor"):
        est.estimate(1.0, qj, imu)
    with pytest.raises(ConfigurationError, match="estimator.yaw"):
        estimator(robot, yaw="compass")


@pytest.mark.parametrize("source", ["contact_jacobian", "gyro"])
def test_an_imu_on_a_moving_link_gives_the_base_through_the_joints(source):
    """An IMU on the chest (past the three waist joints), the waist turning: the base's
    orientation and twist are recovered from it, as from an IMU on the base.

    The IMU's reading is the chest's true orientation and angular velocity (Pinocchio), so an
    estimator that took it for the base's would be off by the waist angles (about 0.1 rad).
    """
    robot = RobotModel.from_parameters(imu_frame="WAIST_R_S")
    q = true_state(robot, noise=0.0)
    waist = [robot.joint_index(n) for n in ("WAIST_Y", "WAIST_P", "WAIST_R")]
    q[7 + np.array(waist)] = (0.1, 0.15, -0.08)
    v = np.zeros(robot.nv)
    v[3:6] = (0.05, -0.1, 0.2)  # base angular velocity (local frame)
    v[6 + np.array(waist)] = (0.4, -0.3, 0.5)
    est = estimator(robot, base_velocity=source, yaw="imu")
    for name, pose in anchor_poses(robot, est, q).items():
        est.set_anchor(name, pose)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, v)
    fid = robot.imu_frame_id
    R_imu = pin.updateFramePlacement(robot.model, data, fid).rotation
    gyro = pin.getFrameVelocity(robot.model, data, fid, pin.ReferenceFrame.LOCAL).angular
    qd = v[6:]
    est.estimate(-0.001, q[7:] - 0.001 * qd, ImuReading(pin.Quaternion(R_imu).coeffs(), gyro))
    s = est.estimate(0.0, q[7:], ImuReading(pin.Quaternion(R_imu).coeffs(), gyro))
    assert est.imu_outliers == 0  # the feet agree with it (a chest taken for the base: 9 deg)
    np.testing.assert_allclose(np.abs(s.q[3:7] @ q[3:7]), 1.0, atol=1e-12)
    np.testing.assert_allclose(s.q[:3], q[:3], atol=1e-9)
    if source == "gyro":  # the gyro's angular velocity, less the waist's share of it
        np.testing.assert_allclose(s.v[3:6], v[3:6], atol=1e-9)
