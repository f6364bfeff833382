"""qp_controller acts on time stamps, not on arrival: stamped set-points and IMU pairing.

A fake robot (this test) publishes joint states and IMU samples with chosen stamps and order;
the controller node runs in the same process, so the test reads its task targets and estimate
after each answered cycle.
"""

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rosutil import spin_until
from sensor_msgs.msg import Imu, JointState

from constraint_msgs.msg import BoundCommand
from controller_pkg.robot_model import RobotModel
from controller_pkg.ros.qp_controller import QpControllerNode

ROBOT = RobotModel.jvrc1()
PERIOD_NS = 5_000_000
T0_NS = 1_000_000_000


def stamp(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class FakeRobot(Node):
    def __init__(self, context):
        super().__init__("fake_robot", context=context)
        self.js = self.create_publisher(JointState, "/joint_states", 10)
        self.imu = self.create_publisher(Imu, "/imu", 10)
        self.posture = self.create_publisher(JointState, "/controller/targets/posture", 10)
        self.bounds = self.create_publisher(BoundCommand, "/controller/bounds", 10)
        self.answers = []
        self.create_subscription(JointState, "/joint_commands", self.answers.append, 10)

    def state(self, t_ns):
        msg = JointState(name=list(ROBOT.joint_names),
                         position=ROBOT.q_reference[7:].tolist())
        msg.header.stamp = stamp(t_ns)
        self.js.publish(msg)

    def imu_sample(self, t_ns, roll=0.0):
        msg = Imu()
        msg.header.stamp = stamp(t_ns)
        msg.orientation.x, msg.orientation.w = np.sin(roll / 2), np.cos(roll / 2)
        self.imu.publish(msg)


def answered(robot, t_ns):
    key = (t_ns // 1_000_000_000, t_ns % 1_000_000_000)
    return any((a.header.stamp.sec, a.header.stamp.nanosec) == key for a in robot.answers)


def setup(ros_context, executor, params=()):
    from rclpy.parameter import Parameter

    ctl = QpControllerNode(context=ros_context, parameter_overrides=[
        Parameter("constraints.elbow.type", value="joint_position"),
        Parameter("constraints.elbow.joints", value=["R_ELBOW_P"]),
        Parameter("constraints.elbow.formulation.type", value="adaptive_gains"),
        Parameter("constraints.elbow.formulation.h_d", value=0.1), *params])
    robot = FakeRobot(ros_context)
    executor.add_node(ctl)
    executor.add_node(robot)
    assert spin_until(executor, lambda: ctl.count_publishers("/joint_states") > 0
                      and robot.posture.get_subscription_count() > 0
                      and robot.bounds.get_subscription_count() > 0
                      and robot.js.get_subscription_count() > 0, timeout=10.0)
    return ctl, robot


def step(executor, robot, t_ns, roll=0.0):
    robot.imu_sample(t_ns, roll)
    robot.state(t_ns)
    assert spin_until(executor, lambda: answered(robot, t_ns), timeout=5.0)


def test_stamped_targets_and_bounds_apply_at_the_cycle_of_their_stamp(ros_context, executor):
    ctl, robot = setup(ros_context, executor)
    step(executor, robot, T0_NS)
    due = T0_NS + 20 * PERIOD_NS
    target = JointState(name=["R_SHOULDER_P"], position=[-0.4])
    target.header.stamp = stamp(due)
    robot.posture.publish(target)
    bound = BoundCommand(constraint_name="elbow", row=0, bound=-1.0, rate=0.0)
    bound.header.stamp = stamp(due)
    robot.bounds.publish(bound)
    j = ROBOT.joint_index("R_SHOULDER_P")
    old = ctl.tasks["posture"].target[j]
    old_bound = ctl.constraints["elbow"].geometry.bound.value(due * 1e-9).copy()
    for k in range(1, 25):
        t_ns = T0_NS + k * PERIOD_NS
        step(executor, robot, t_ns)
        now = ctl.tasks["posture"].target[j]
        b = ctl.constraints["elbow"].geometry.bound.value(t_ns * 1e-9)
        if t_ns < due:
            assert now == old, f"target applied early, at {t_ns} ns"
            np.testing.assert_array_equal(b, old_bound)
        else:
            assert now == -0.4, f"target not applied at {t_ns} ns"
            assert b[0] == -1.0
    # other joints kept their targets (a partial posture target)
    assert np.count_nonzero(ctl.tasks["posture"].target != ROBOT.q_reference[7:]) == 1


def _roll(ctl) -> float:
    q = ctl.controller.kin.q[3:7]  # estimated base quaternion xyzw
    return 2.0 * np.arctan2(q[0], q[3])


def test_a_cycle_uses_the_imu_sample_of_its_own_state(ros_context, executor):
    from rclpy.parameter import Parameter

    ctl, robot = setup(ros_context, executor, [Parameter("imu_timeout", value=1.0)])
    step(executor, robot, T0_NS, roll=0.0)
    t1 = T0_NS + PERIOD_NS
    robot.state(t1)  # the joint state first, its IMU sample (tilted) later
    spin_until(executor, lambda: answered(robot, t1), timeout=0.5)
    assert not answered(robot, t1), "answered before the IMU sample of its time"
    robot.imu_sample(t1, roll=0.05)
    assert spin_until(executor, lambda: answered(robot, t1), timeout=5.0)
    assert abs(_roll(ctl) - 0.05) < 1e-6
    assert ctl.imu_stale == 0


def test_a_state_whose_imu_sample_does_not_come_runs_after_imu_timeout(ros_context, executor):
    """An IMU that stops must not stall the loop: the state runs with the last sample at the
    second check after it came (every ``imu_timeout``, 0.1 s in real time), counted as stale."""
    import time

    ctl, robot = setup(ros_context, executor)
    step(executor, robot, T0_NS, roll=0.02)
    assert spin_until(executor, lambda: answered(robot, T0_NS), timeout=5.0)
    t1 = T0_NS + PERIOD_NS
    start = time.perf_counter()
    robot.state(t1)  # no IMU sample for it, ever
    assert spin_until(executor, lambda: answered(robot, t1), timeout=1.0)
    waited = time.perf_counter() - start
    print(f"answered after {1e3 * waited:.1f} ms without its IMU sample")
    assert ctl.imu_stale == 1
    assert abs(_roll(ctl) - 0.02) < 1e-6  # the last sample's tilt
    assert waited >= 0.05  # it did wait for its sample (two checks 0.1 s apart, give or take)
