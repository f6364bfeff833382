"""Publish sample constraint_msgs at a fixed rate: a smoke test of the message package over DDS.

Run: ``constraint_talker --ros-args -p rate_hz:=50.0 -p count:=100``
"""

import math
import sys

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from constraint_msgs.msg import (
    BoundCommand,
    ConstraintState,
    ConstraintStateArray,
    ControllerStatus,
)
from controller_pkg.ros.command_line import answer_help


class ConstraintTalker(Node):
    """Publishes one ConstraintStateArray, ControllerStatus and BoundCommand per tick."""

    def __init__(self, **kwargs):
        super().__init__("constraint_talker", **kwargs)
        self.declare_parameter(
            "rate_hz", 50.0,
            ParameterDescriptor(
                description="publication rate [Hz]",
                floating_point_range=[FloatingPointRange(from_value=0.1, to_value=1000.0)],
            ),
        )
        self.declare_parameter(
            "count", 0,
            ParameterDescriptor(
                description="ticks to publish before exiting; 0 publishes forever",
                integer_range=[IntegerRange(from_value=0, to_value=1_000_000)],
            ),
        )
        self.count = self.get_parameter("count").value
        self.sent = 0
        self.pub_states = self.create_publisher(
            ConstraintStateArray, "/controller/constraints", 10
        )
        self.pub_status = self.create_publisher(ControllerStatus, "/controller/status", 10)
        self.pub_bound = self.create_publisher(BoundCommand, "/controller/bounds", 10)
        self.timer = self.create_timer(1.0 / self.get_parameter("rate_hz").value, self.tick)

    @property
    def done(self) -> bool:
        """True once ``count`` ticks were published (never when count is 0)."""
        return 0 < self.count <= self.sent

    def tick(self):
        """Publish one message of each type; the values follow the tick number."""
        if self.done:
            return
        k = self.sent
        stamp = self.get_clock().now().to_msg()
        states = ConstraintStateArray()
        states.header.stamp = stamp
        states.header.frame_id = "world"
        states.states = [
            ConstraintState(
                name="elbow_r_waist", geometry="distance", formulation="adaptive_gains",
                active=k % 2 == 0, h=0.04 * math.cos(0.1 * k), hd=-0.004 * math.sin(0.1 * k),
                bound=0.06, bound_rate=0.0, kp=float(k), kv=2.0, safety_margin=0.04,
            )
        ]
        status = ControllerStatus(
            qp_status=ControllerStatus.QP_SOLVED, qp_status_text="solved", iterations=2,
            estimate_time_us=50.0, build_time_us=200.0, solve_time_us=300.0,
            total_time_us=550.0, qp_failures=0, missed_deadlines=0, cycle_count=k,
        )
        status.header.stamp = stamp
        self.pub_states.publish(states)
        self.pub_status.publish(status)
        bound = BoundCommand(constraint_name="elbow_r_waist", bound=0.06 + 1e-3 * k)
        self.pub_bound.publish(bound)
        self.sent += 1


def main(args=None):
    """Console script entry point."""
    answer_help("constraint_talker", __doc__,
                "constraint_talker --ros-args -p rate_hz:=50.0 -p count:=100", args)
    rclpy.init(args=args)
    node = ConstraintTalker()
    try:
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        node.get_logger().info(f"published {node.sent} ticks")
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
