"""The closed loop through a ros2_control robot's interface (launch-less, lockstep).

sim_bridge in ``command_interface: ros2_control`` offers what a ros2_control robot does: a
forward_command_controller's ``/<name>/commands`` (std_msgs/Float64MultiArray of q*, in its
``joints`` order), /joint_states as joint_state_broadcaster publishes it (that order, position,
velocity and effort, NaN where an interface is missing) and the imu_sensor_broadcaster's Imu.
qp_controller in ``command_interface: forward_command`` drives it. Judged from ground truth.
"""

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from harness import ROBOT, ClosedLoop
from rclpy.node import Node
from rosutil import spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from controller_pkg.errors import ConfigurationError
from controller_pkg.ros.qp_controller import QpControllerNode

CONTROLLER = "forward_position_controller"
IMU_TOPIC = "/imu_sensor_broadcaster/imu"
#: The robot's hardware order: not the model's (reversed), so a missed mapping shows.
HARDWARE_ORDER = list(reversed(ROBOT.joint_names))


def _loop(ros_context, executor, sim_params=None, **controller):
    sim = {"command_interface": "ros2_control",
           "ros2_control": {"controller_name": CONTROLLER, "joints": HARDWARE_ORDER,
                            "imu_topic": IMU_TOPIC}, **(sim_params or {})}
    params = {"command_interface": "forward_command",
              "forward_command": {"topic": f"/{CONTROLLER}/commands", "joints": HARDWARE_ORDER},
              "imu_topic": IMU_TOPIC, **controller}
    return ClosedLoop(ros_context, executor, sim_params=sim, controller_params=params)


class Wire(Node):
    """What crosses the ros2_control interface, as another participant sees it."""

    def __init__(self, context):
        super().__init__("ros2_control_wire", context=context)
        self.commands, self.states, self.legacy = [], [], []
        self.create_subscription(Float64MultiArray, f"/{CONTROLLER}/commands",
                                 self.commands.append, 100)
        self.create_subscription(JointState, "/joint_states", self.states.append, 100)
        self.create_subscription(JointState, "/joint_commands", self.legacy.append, 100)


def test_stands_and_tracks_a_hand_target_through_forward_command(ros_context, executor):
    loop = _loop(ros_context, executor)
    wire = Wire(ros_context)
    executor.add_node(wire)
    assert loop.run_for(0.5)
    z0 = loop.truth.q()[2]
    pub = loop.truth.create_publisher(PointStamped, "/controller/targets/right_hand", 10)
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout=5.0)
    hand0 = loop.truth.frame("r_wrist")
    offset = np.array([0.08, 0.0, 0.06])
    task = loop.controller.tasks["right_hand"]
    target = loop.controller.controller.kin.data.oMf[task.frame_id].translation + offset
    msg = PointStamped()
    msg.header.frame_id = "world"
    msg.point.x, msg.point.y, msg.point.z = (float(x) for x in target)
    pub.publish(msg)
    assert loop.run_for(3.0)

    truth, status = loop.truth, loop.truth.status[-1]
    err = np.linalg.norm(truth.frame("r_wrist") - hand0 - offset)
    heights = [b.pose.pose.position.z for b in truth.base]
    print(f"forward_command: true hand error {1e3 * err:.1f} mm after 3 s, base height range "
          f"{1e3 * (max(heights) - min(heights)):.2f} mm, {loop.sim.commands_accepted} "
          f"commands for {loop.sim.steps} steps")
    assert err < 0.015
    assert abs(truth.q()[2] - z0) < 5e-3
    assert status.qp_failures == 0 and status.rejected_inputs == 0
    # every period advanced on its answer: the lockstep handshake by order held
    assert loop.sim.missed_deadlines == 0 and loop.sim.rejected_commands == 0
    assert loop.sim.commands_accepted >= loop.sim.steps
    # the wire is ros2_control's: hardware order, three arrays, no /joint_commands at all
    state = wire.states[-1]
    assert list(state.name) == HARDWARE_ORDER
    assert len(state.velocity) == len(state.effort) == len(HARDWARE_ORDER)
    assert np.isnan(state.effort).all()
    assert wire.commands and not wire.legacy
    cmd = np.asarray(wire.commands[-1].data)
    q_true = dict(zip(truth.joints[-1].name, truth.joints[-1].position, strict=True))
    # the command, read in the hardware order, is near each named joint (within the leash)
    assert np.abs(cmd - [q_true[n] for n in HARDWARE_ORDER]).max() < 0.2


def test_missing_joint_in_joint_states_is_rejected_and_counted(ros_context, executor):
    from rclpy.parameter import Parameter

    # no IMU here: each state is used at once instead of waiting for its IMU sample
    controller = QpControllerNode(context=ros_context,
                                  parameter_overrides=[Parameter("sync_imu", value=False)])
    executor.add_node(controller)
    pub = Node("partial_broadcaster", context=ros_context)
    executor.add_node(pub)
    js = pub.create_publisher(JointState, "/joint_states", 10)
    assert spin_until(executor, lambda: js.get_subscription_count() > 0, timeout=5.0)
    msg = JointState(name=HARDWARE_ORDER[1:], position=[0.0] * (len(HARDWARE_ORDER) - 1))
    for k in range(3):
        msg.header.stamp.nanosec = 5_000_000 * (k + 1)
        js.publish(msg)
        assert spin_until(executor, lambda k=k: controller.rejected > k, timeout=5.0)
    assert controller.faults.counts["joint_states"] == 3
    assert HARDWARE_ORDER[0] in controller.last_error


@pytest.mark.parametrize(("joints", "message"), [
    (HARDWARE_ORDER[1:], "missing"),
    ([*HARDWARE_ORDER, "NO_SUCH_JOINT"], "unknown"),
    ([*HARDWARE_ORDER, HARDWARE_ORDER[0]], "repeated"),
])
def test_a_bad_forward_joint_order_fails_at_start_naming_the_parameter(ros_context, joints,
                                                                       message):
    from harness import overrides

    params = {"command_interface": "forward_command", "forward_command": {"joints": joints}}
    with pytest.raises(ConfigurationError, match=rf"forward_command\.joints.*{message}"):
        QpControllerNode(context=ros_context, parameter_overrides=overrides(params))


def test_sim_rejects_a_command_of_the_wrong_length_and_holds(ros_context, executor):
    loop = _loop(ros_context, executor, {"lockstep": {"timeout": 0.02}})
    assert loop.run_for(0.2)
    # the controller stops; a bad forward command arrives instead
    loop.kill_controller()
    pub = loop.truth.create_publisher(Float64MultiArray, f"/{CONTROLLER}/commands", 10)
    assert spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout=5.0)
    pub.publish(Float64MultiArray(data=[0.0] * (len(HARDWARE_ORDER) - 1)))
    assert spin_until(executor, lambda: loop.sim.rejected_commands >= 1, timeout=5.0)
    assert loop.sim.sim.guard.rejected["length"] == 1
    assert "31 values for 32 joints" in loop.sim.last_rejection
    missed = loop.sim.missed_deadlines
    assert loop.run_for(0.5)  # the watchdog holds the last valid command
    assert loop.sim.missed_deadlines - missed >= 99
    assert abs(loop.truth.q()[2] - loop.truth.base[0].pose.pose.position.z) < 5e-3


def test_stands_in_real_time_through_forward_command(ros_context, executor):
    """Real time (a robot's controller_manager): each command answers the last state."""
    loop = _loop(ros_context, executor, {"mode": "realtime", "realtime": {"pacing": "executor"}})
    assert loop.run_for(0.5)
    z0 = loop.truth.q()[2]
    assert loop.run_for(2.0)
    print(f"real time: {loop.sim.commands_accepted} commands for {loop.sim.steps} steps, "
          f"{loop.sim.missed_deadlines} missed, {loop.sim.late_commands} late, "
          f"{loop.sim.stale_commands} stale")
    assert abs(loop.truth.q()[2] - z0) < 5e-3
    assert loop.sim.rejected_commands == 0 and loop.sim.stale_commands == 0
    # the commands are taken (each answering the last state); how many arrive in time depends
    # on the machine's load (20 % to 95 % of the periods measured, printed), not asserted
    assert loop.sim.commands_accepted >= 10
