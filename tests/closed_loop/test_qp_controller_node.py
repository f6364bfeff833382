"""qp_controller against sim_bridge in one process (launch-less), judged from ground truth."""

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from harness import ClosedLoop
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rosutil import spin_until
from sensor_msgs.msg import JointState

from constraint_msgs.msg import BoundCommand, ControllerStatus
from controller_pkg.errors import ConfigurationError
from controller_pkg.ros.qp_controller import QpControllerNode

FEET = ("L_ANKLE_P_S", "R_ANKLE_P_S")


def feet_xy(truth, i=-1):
    return np.array([truth.frame(f, i)[:2] for f in FEET])


def test_stands_10_s_under_qp_control(ros_context, executor):
    loop = ClosedLoop(ros_context, executor)
    assert loop.run_for(0.2)
    z0, feet0 = loop.truth.q()[2], feet_xy(loop.truth)
    assert loop.run_for(10.0)
    truth, status = loop.truth, loop.truth.status[-1]
    heights = [truth.base[i].pose.pose.position.z for i in range(len(truth.base))]
    slide = np.abs(feet_xy(truth) - feet0).max()
    print(f"base height drift {1e3 * (max(heights) - min(heights)):.2f} mm, "
          f"feet slide {1e3 * slide:.3f} mm, step {status.total_time_us:.0f} us")
    assert abs(truth.q()[2] - z0) < 5e-3
    assert slide < 1e-3
    assert status.qp_failures == 0
    assert status.qp_status == ControllerStatus.QP_SOLVED
    assert loop.sim.rejected_commands == 0 and loop.sim.missed_deadlines == 0
    assert status.cycle_count >= 2000


def _target(loop, offset):
    ctl = loop.controller
    task = ctl.tasks["right_hand"]
    p = ctl.controller.kin.data.oMf[task.frame_id].translation + np.asarray(offset)
    msg = PointStamped()
    msg.header.frame_id = "world"
    msg.point.x, msg.point.y, msg.point.z = (float(x) for x in p)
    return msg, p


def test_reaches_a_right_hand_target_10_cm_away_and_holds_it(ros_context, executor):
    loop = ClosedLoop(ros_context, executor)
    assert loop.run_for(0.5)
    pub = loop.truth.create_publisher(PointStamped, "/controller/targets/right_hand", 10)
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout=5.0)
    hand0 = loop.truth.frame("r_wrist")
    offset = np.array([0.08, 0.0, 0.06])  # 10 cm forward and up
    msg, target = _target(loop, offset)
    pub.publish(msg)
    assert spin_until(executor, lambda: loop.controller.tasks["right_hand"].target is not None
                      and np.allclose(loop.controller.tasks["right_hand"].target, target),
                      timeout=5.0)
    assert loop.run_for(2.0)
    err_2s = np.linalg.norm(loop.truth.frame("r_wrist") - hand0 - offset)
    errors = []
    for _ in range(5):
        assert loop.run_for(0.2)
        errors.append(np.linalg.norm(loop.truth.frame("r_wrist") - hand0 - offset))
    print(f"true hand error 2 s after the target: {1e3 * err_2s:.1f} mm; "
          f"over the next second: max {1e3 * max(errors):.1f} mm")
    assert err_2s < 0.015
    assert max(errors) < 0.015
    assert loop.truth.status[-1].qp_failures == 0


def test_bound_change_by_topic_takes_effect(ros_context, executor):
    params = {"constraints": {"r_elbow": {
        "type": "joint_position", "joints": ["R_ELBOW_P"],
        "formulation": {"type": "adaptive_gains", "h_d": 0.1}}}}
    loop = ClosedLoop(ros_context, executor, controller_params=params)
    assert loop.run_for(0.5)
    elbow0 = loop.truth.joint("R_ELBOW_P")
    new_lower = elbow0 - 0.1  # raised from the URDF's -2.5 rad to 0.1 rad below the elbow
    bounds = loop.truth.create_publisher(BoundCommand, "/controller/bounds", 10)
    posture = loop.truth.create_publisher(JointState, "/controller/targets/posture", 10)
    assert spin_until(executor, lambda: bounds.get_subscription_count() > 0
                      and posture.get_subscription_count() > 0, timeout=5.0)
    bounds.publish(BoundCommand(constraint_name="r_elbow", row=0, bound=new_lower, rate=0.0))
    assert loop.run_for(0.2)
    # Drive the elbow 0.4 rad down: through the new bound, far from the URDF's.
    posture.publish(JointState(name=["R_ELBOW_P"], position=[elbow0 - 0.4]))
    assert loop.run_for(3.0)
    reported = [s for s in loop.truth.constraints[-1].states if s.name.startswith("r_elbow")]
    lower = [s for s in reported if s.bound == pytest.approx(new_lower)]
    lowest = min(loop.truth.joint("R_ELBOW_P", i) for i in range(-600, 0))
    elbow = loop.truth.joint("R_ELBOW_P")
    print(f"R_ELBOW_P {elbow0:.4f} -> {elbow:.4f} rad (lowest {lowest:.4f}), "
          f"new lower bound {new_lower:.4f}")
    assert len(lower) == 1 and lower[0].active
    assert lowest > new_lower - 0.01  # the paper's joint tolerance
    assert elbow < new_lower + 0.03  # it went down to the bound, not stopped early
    assert loop.truth.status[-1].qp_failures == 0


def test_killed_and_restarted_controller_does_not_drop_the_robot(ros_context, executor):
    # The simulator waits up to 50 ms for each answer, then holds. With 10 ms, one executor
    # running both nodes under a load of 5+ missed nearly every deadline of the new controller
    # too (379 of 390): the robot, commanded late every cycle, slid 3.7 mm; not what this tests.
    loop = ClosedLoop(ros_context, executor, sim_params={"lockstep": {"timeout": 0.05}})
    assert loop.run_for(1.0)
    z0, feet0 = loop.truth.q()[2], feet_xy(loop.truth)
    loop.kill_controller()
    missed0 = loop.sim.missed_deadlines
    assert loop.run_for(0.5)  # the sim times out every step and holds the last command
    assert loop.sim.missed_deadlines - missed0 >= 90
    loop.start_controller()
    assert loop.run_for(2.0)
    assert abs(loop.truth.q()[2] - z0) < 5e-3
    assert np.abs(feet_xy(loop.truth) - feet0).max() < 1e-3
    assert loop.sim.rejected_commands == 0  # the new controller resynchronised: no jump
    assert loop.sim.clamped_commands["rate_limit"] == 0
    assert loop.controller.qp_failures == 0 and loop.controller.cycles >= 390


def test_failed_qp_holds_counts_and_retries(ros_context, executor):
    loop = ClosedLoop(ros_context, executor, controller_params={"qp": {"max_iter": 1}})
    assert loop.run_for(1.0)
    ctl = loop.controller
    status = loop.truth.status[-1]
    assert ctl.qp_failures > 50 and ctl.qp_failures - 1 <= status.qp_failures <= ctl.qp_failures
    assert any(s.qp_status == ControllerStatus.QP_ERROR for s in loop.truth.status)
    assert loop.sim.missed_deadlines == 0  # every state was answered (held command)
    assert loop.truth.q()[2] > 0.8  # and the robot still stands


def test_bad_input_is_rejected_and_the_controller_keeps_running(ros_context, executor):
    loop = ClosedLoop(ros_context, executor)
    assert loop.run_for(0.3)
    ctl = loop.controller
    node = loop.truth
    targets = node.create_publisher(PointStamped, "/controller/targets/right_hand", 10)
    bounds = node.create_publisher(BoundCommand, "/controller/bounds", 10)
    assert spin_until(executor, lambda: targets.get_subscription_count() > 0
                      and bounds.get_subscription_count() > 0, timeout=5.0)
    target0 = ctl.tasks["right_hand"].target.copy()

    def send_and_expect(publish, text):
        before = ctl.rejected
        publish()
        assert spin_until(executor, lambda: ctl.rejected > before, timeout=5.0), text
        assert text in ctl.last_error, ctl.last_error

    nan = PointStamped()
    nan.header.frame_id = "world"
    nan.point.x = float("nan")
    send_and_expect(lambda: targets.publish(nan), "NaN")
    far, _ = _target(loop, [5.0, 0.0, 0.0])
    send_and_expect(lambda: targets.publish(far), "targets.max_distance")
    other, _ = _target(loop, [0.01, 0.0, 0.0])
    other.header.frame_id = "camera"
    send_and_expect(lambda: targets.publish(other), "unknown frame 'camera'")
    send_and_expect(lambda: bounds.publish(BoundCommand(constraint_name="nope", bound=0.1)),
                    "unknown constraint 'nope'")
    np.testing.assert_array_equal(ctl.tasks["right_hand"].target, target0)

    result = ctl.set_parameters([Parameter("tasks.posture.kp", value=-1.0)])[0]
    assert not result.successful and "tasks.posture.kp" in result.reason
    result = ctl.set_parameters([Parameter("tasks.posture.type", value="com")])[0]
    assert not result.successful and "read-only" in result.reason
    result = ctl.set_parameters([Parameter("tasks.right_hand.kp", value=80.0)])[0]
    assert result.successful and np.all(ctl.tasks["right_hand"].kp == 80.0)

    cycles = ctl.cycles
    assert loop.run_for(0.5)
    assert ctl.cycles >= cycles + 95 and ctl.qp_failures == 0  # 100 states, some in flight


def test_unreadable_sensor_bytes_are_rejected_and_the_controller_keeps_running(
        ros_context, executor):
    from sensor_msgs.msg import Imu

    loop = ClosedLoop(ros_context, executor)
    assert loop.run_for(0.3)
    ctl = loop.controller
    node = loop.truth
    pubs = {"joint_states": node.create_publisher(JointState, "/joint_states", 10),
            "imu": node.create_publisher(Imu, "/imu", 10)}
    assert spin_until(executor, lambda: all(p.get_subscription_count() >= 1
                                            for p in pubs.values()), timeout=5.0)
    for topic, pub in pubs.items():
        before = ctl.rejected
        pub.publish(b"\x00\x01\x00\x00" + bytes(8))  # a header cut short, published raw
        assert spin_until(executor, lambda b=before: ctl.rejected > b, timeout=5.0), topic
        assert f"{topic} rejected" in ctl.last_error, ctl.last_error
    cycles = ctl.cycles
    assert loop.run_for(0.5)
    assert ctl.cycles >= cycles + 95 and ctl.qp_failures == 0


@pytest.mark.parametrize(("params", "name"), [
    ({"tasks.hand.type": "nope"}, "tasks.hand.type"),
    ({"tasks.hand.type": "frame_position", "tasks.hand.frame": "no_such_frame"}, "no_such_frame"),
    ({"tasks.posture.type": "posture", "tasks.posture.kp": -3.0}, "posture.kp"),
    ({"constraints.c.type": "distance", "constraints.c.formulation.type": "magic"},
     "constraints.c.formulation.type"),
    ({"targets.max_distance": 100.0}, "targets.max_distance"),
])
def test_bad_params_fail_at_start_naming_the_parameter(ros_context, params, name):
    with pytest.raises((ConfigurationError, ParameterException), match=name.replace(".", r"\.")):
        QpControllerNode(context=ros_context,
                         parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
