"""The sim_bridge node: the simulated robot's drivers over ROS 2.

Publishes, at the control rate, what a position-controlled humanoid's drivers publish
(``joint_states``: encoders, ``imu``, ``/clock``) plus ground truth for evaluation
(``sim/ground_truth/base``, ``sim/ground_truth/joints``), and applies ``joint_commands``.

Lockstep (event-driven, never blocks a callback): state k is published and the node returns;
the command stamped with state k's stamp advances the simulation one control period and state
k+1 is published. A wall-clock watchdog holds the last command and counts a missed deadline
when no answer came within ``lockstep.timeout``. Real time: a wall timer at the control rate
advances; the latest valid command applies and a state without its answer by the next tick is a
missed deadline.
"""

import array
import sys
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
)
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import SetBool, Trigger

from controller_pkg.ros.executors import make_executor, spin_until_shutdown
from sim_bridge.errors import CommandRejected, SimulatorConfigurationError, SimulatorError
from sim_bridge.parameters import PARAMETERS, load_robot, simulator_config, validate
from sim_bridge.simulator import Simulator

#: Re-publication period of state 0 while waiting for a first command (lockstep) [s].
_WAITING_REPUBLISH = 0.05


def _descriptor(param) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=f"{param.description}; {param.allowed()}",
                               read_only=True)
    if isinstance(param.default, float):
        desc.dynamic_typing = True  # accept "2000" for 2000.0; the range is checked by validate
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(param.low), to_value=float(param.high))]
    elif isinstance(param.default, int) and not isinstance(param.default, bool) \
            and param.low is not None:
        desc.integer_range = [IntegerRange(from_value=int(param.low), to_value=int(param.high),
                                           step=1)]
    return desc


def _as_bytes_array(values: np.ndarray) -> array.array:
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=float).tobytes())
    return out


class SimBridgeNode(Node):
    """MuJoCo robot as a ROS 2 node (see the module docstring).

    Attributes (counters, for tests and diagnostics):
        steps: control periods advanced since start (cumulative over resets).
        missed_deadlines: periods advanced without the answering command.
        commands_accepted: valid commands applied.
        rejected_commands: commands refused (bad names/lengths/values/steps).
        stale_commands: commands whose stamp answers no pending state (ignored).
        last_rejection: reason of the last refused command.
        paused: whether the simulation is paused.

    Raises:
        SimulatorConfigurationError: a bad parameter (message names it and its range).
        SimulatorError, controller_pkg.errors.ControllerError: the model could not be built.
    """

    def __init__(self, node_name: str = "sim_bridge", **kwargs):
        super().__init__(node_name, **kwargs)
        try:
            self._setup()
        except Exception:
            self.destroy_node()
            raise

    # ------------------------------------------------------------------ set-up
    def _declare_parameters(self) -> dict:
        values = {}
        for param in PARAMETERS:
            try:
                value = self.declare_parameter(param.name, param.default,
                                               _descriptor(param)).value
            except ParameterException as exc:
                raise SimulatorConfigurationError(
                    param.name, f"{exc}; allowed: {param.allowed()} ({param.description})"
                ) from None
            values[param.name] = value
        return validate(values)

    def _setup(self) -> None:
        p = self._declare_parameters()
        self.params = p
        robot = load_robot(p)
        self.sim = Simulator(robot, simulator_config(p, robot.joint_names))
        self.joint_names = list(self.sim.joint_names)
        self.lockstep = p["mode"] == "lockstep"
        self.timeout = p["lockstep.timeout"]
        self.wait_for_first_command = p["lockstep.wait_for_first_command"]
        self.publish_velocities = p["joint_states.publish_velocities"]
        self.gt_decimation = p["ground_truth.decimation"]
        self.warning_period = p["command.warning_period"]

        self.steps = 0
        self.missed_deadlines = 0
        self.commands_accepted = 0
        self.rejected_commands = 0
        self.stale_commands = 0
        self.resets = 0
        self.last_rejection = ""
        self.paused = False
        self._controller_seen = False
        self._answered = False  # the pending state k got its command
        self._last_publish = 0.0
        self._last_command_stamp = -1  # real time: stamp of the latest command
        self._index_cache: dict[tuple, np.ndarray | None] = {tuple(self.joint_names): None}

        qos = QoSProfile(depth=10)
        self._pub_js = self.create_publisher(JointState, "joint_states", qos)
        self._pub_imu = self.create_publisher(Imu, "imu", qos)
        self._pub_clock = self.create_publisher(Clock, "/clock", qos)
        self._pub_gt_base = self.create_publisher(Odometry, "sim/ground_truth/base", qos)
        self._pub_gt_joints = self.create_publisher(JointState, "sim/ground_truth/joints", qos)
        self.create_subscription(JointState, "joint_commands", self._on_command, qos)
        self.create_service(Trigger, "sim/reset", self._on_reset)
        self.create_service(SetBool, "sim/pause", self._on_pause)
        self._build_messages(robot)

        if self.lockstep:
            period = _WAITING_REPUBLISH if self.timeout == 0 else min(
                _WAITING_REPUBLISH, self.timeout / 4)
            self._drive_timer = self.create_timer(period, self._on_watchdog)
        else:
            self._drive_timer = self.create_timer(self.sim.control_period, self._on_tick)
        self.get_logger().info(
            f"{len(self.joint_names)} joints, {self.sim.model.nbody - 1} bodies, "
            f"mass {float(np.sum(self.sim.model.body_mass)):.3f} kg; "
            f"{p['mode']} at {p['control_rate']:g} Hz (physics {p['physics_rate']:g} Hz); "
            f"state 0 at t={self.sim.time:.3f} s")
        self._publish_state()

    def _build_messages(self, robot) -> None:
        n = self.sim.config.noise
        self._js = JointState()
        self._js.name = list(self.joint_names)
        self._imu = Imu()
        self._imu.header.frame_id = robot.imu_frame
        cov = np.zeros(9)
        for std, field in ((n.imu_orientation_std, "orientation_covariance"),
                           (n.imu_gyro_std, "angular_velocity_covariance"),
                           (n.imu_accel_std, "linear_acceleration_covariance")):
            cov[[0, 4, 8]] = std**2
            setattr(self._imu, field, cov.tolist())
        self._clock_msg = Clock()
        self._gt_base = Odometry()
        self._gt_base.header.frame_id = "world"
        self._gt_base.child_frame_id = self.sim.mj.root_body
        self._gt_joints = JointState()
        self._gt_joints.name = list(self.joint_names)

    # ------------------------------------------------------------------ state publication
    def _publish_state(self) -> None:
        if not self.context.ok():
            return  # shutting down
        sim = self.sim
        sec, nanosec = divmod(sim.time_ns, 1_000_000_000)
        stamp = Time(sec=sec, nanosec=nanosec)
        joints = sim.read_joints(self.publish_velocities)
        js = self._js
        js.header.stamp = stamp
        js.position = _as_bytes_array(joints.position)
        if joints.velocity is not None:
            js.velocity = _as_bytes_array(joints.velocity)
        imu = sim.read_imu()
        m = self._imu
        m.header.stamp = stamp
        o = imu.orientation_xyzw
        m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = o.tolist()
        w = imu.angular_velocity
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = w.tolist()
        a = imu.linear_acceleration
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = a.tolist()
        self._clock_msg.clock = stamp
        # what the controller waits for goes out first; the rest overlaps with its work
        self._answered = False
        self._last_publish = time.monotonic()
        self._pub_js.publish(js)
        self._pub_imu.publish(m)
        self._pub_clock.publish(self._clock_msg)
        if sim.step_count % self.gt_decimation == 0:
            self._publish_ground_truth(stamp)

    def _publish_ground_truth(self, stamp: Time) -> None:
        gt = self.sim.ground_truth()
        b = self._gt_base
        b.header.stamp = stamp
        pose, twist = b.pose.pose, b.twist.twist
        pose.position.x, pose.position.y, pose.position.z = gt.base_position.tolist()
        (pose.orientation.x, pose.orientation.y, pose.orientation.z,
         pose.orientation.w) = gt.base_orientation_xyzw.tolist()
        twist.linear.x, twist.linear.y, twist.linear.z = gt.base_linear_velocity.tolist()
        twist.angular.x, twist.angular.y, twist.angular.z = gt.base_angular_velocity.tolist()
        j = self._gt_joints
        j.header.stamp = stamp
        j.position = _as_bytes_array(gt.position)
        j.velocity = _as_bytes_array(gt.velocity)
        j.effort = _as_bytes_array(gt.effort)
        self._pub_gt_base.publish(b)
        self._pub_gt_joints.publish(j)

    def _republish_state(self) -> None:
        self._last_publish = time.monotonic()
        self._pub_js.publish(self._js)
        self._pub_imu.publish(self._imu)
        self._pub_clock.publish(self._clock_msg)

    def _advance(self) -> None:
        self.sim.advance()
        self.steps += 1
        self._publish_state()

    # ------------------------------------------------------------------ commands
    def _accept(self, msg: JointState) -> None:
        try:
            key = tuple(msg.name)
            if key in self._index_cache:
                index = self._index_cache[key]
            else:
                if not key:
                    raise CommandRejected("no joint names (commands are matched by name)")
                index = self.sim.joint_map(key)
                if len(self._index_cache) < 64:
                    self._index_cache[key] = index
            self.sim.set_command(np.asarray(msg.position), np.asarray(msg.velocity), index)
            self.commands_accepted += 1
        except CommandRejected as exc:
            self.rejected_commands += 1
            self.last_rejection = exc.reason
            self.get_logger().warning(
                f"rejected joint_commands: {exc.reason}; holding the last valid command "
                f"({self.rejected_commands} rejected so far)",
                throttle_duration_sec=self.warning_period)

    def _on_command(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if not self.lockstep:
            self._controller_seen = True
            self._accept(msg)
            self._last_command_stamp = stamp
            return
        if stamp != self.sim.time_ns or self._answered:
            self.stale_commands += 1
            return
        self._controller_seen = True
        self._answered = True
        self._accept(msg)
        if not self.paused:
            self._advance()

    # ------------------------------------------------------------------ timers
    def _on_watchdog(self) -> None:
        if self.paused:
            return
        waited = time.monotonic() - self._last_publish
        if not self._controller_seen and self.wait_for_first_command:
            if waited >= _WAITING_REPUBLISH:
                self._republish_state()
            return
        if self.timeout > 0 and waited >= self.timeout:
            self.missed_deadlines += 1
            self.get_logger().warning(
                f"no joint_commands for t={self.sim.time:.3f} s within {self.timeout:g} s: "
                f"holding the last command ({self.missed_deadlines} missed deadlines)",
                throttle_duration_sec=self.warning_period)
            self._advance()

    def _on_tick(self) -> None:
        if self.paused:
            return
        if self._controller_seen and self._last_command_stamp != self.sim.time_ns:
            self.missed_deadlines += 1
        self._advance()

    # ------------------------------------------------------------------ services
    def _on_reset(self, request, response):
        del request
        self.sim.reset()
        self.resets += 1
        self._last_command_stamp = -1
        response.success = True
        response.message = f"reset to the initial posture; state 0 at t={self.sim.time:.3f} s"
        self.get_logger().info(response.message)
        self._publish_state()
        return response

    def _on_pause(self, request, response):
        was = self.paused
        self.paused = bool(request.data)
        response.success = True
        response.message = "paused" if self.paused else "running"
        if was and not self.paused and self.lockstep:
            if self._answered:
                self._advance()  # the answer arrived while paused
            else:
                self._last_publish = time.monotonic()  # restart the deadline
        return response


def main(args=None) -> int:
    """Console script ``sim_bridge``: ``sim_bridge --ros-args --params-file FILE.yaml``."""
    from controller_pkg.errors import ControllerError

    rclpy.init(args=args)
    node = None
    try:
        node = SimBridgeNode()
        executor = make_executor(node.params["executor"], node.context)
        executor.add_node(node)
        spin_until_shutdown(executor, node.context)
    except (SimulatorError, ControllerError) as exc:
        print(f"sim_bridge: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
