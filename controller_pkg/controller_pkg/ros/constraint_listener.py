"""Count and print the constraint_msgs received: the other half of ``constraint_talker``.

Run: ``constraint_listener --ros-args -p count:=100`` (exits after ``count`` status messages).
"""

import sys

import rclpy
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rclpy.node import Node

from constraint_msgs.msg import BoundCommand, ConstraintStateArray, ControllerStatus
from controller_pkg.ros.command_line import answer_help


class ConstraintListener(Node):
    """Subscribes to the controller's topics and keeps what arrived."""

    def __init__(self, **kwargs):
        super().__init__("constraint_listener", **kwargs)
        self.declare_parameter(
            "count", 0,
            ParameterDescriptor(
                description="status messages to receive before exiting; 0 listens forever",
                integer_range=[IntegerRange(from_value=0, to_value=1_000_000)],
            ),
        )
        self.count = self.get_parameter("count").value
        self.states: list[ConstraintStateArray] = []
        self.statuses: list[ControllerStatus] = []
        self.bounds: list[BoundCommand] = []
        self.create_subscription(
            ConstraintStateArray, "/controller/constraints", self.states.append, 10
        )
        self.create_subscription(ControllerStatus, "/controller/status", self.on_status, 10)
        self.create_subscription(BoundCommand, "/controller/bounds", self.bounds.append, 10)

    @property
    def done(self) -> bool:
        """True once ``count`` status messages arrived (never when count is 0)."""
        return 0 < self.count <= len(self.statuses)

    def on_status(self, msg: ControllerStatus):
        """Keep the status and log a line every 10."""
        self.statuses.append(msg)
        if msg.cycle_count % 10 == 0:
            self.get_logger().info(
                f"status cycle {msg.cycle_count}: {msg.qp_status_text}, "
                f"{len(self.states)} constraint arrays, {len(self.bounds)} bound commands"
            )


def main(args=None):
    """Console script entry point."""
    answer_help("constraint_listener", __doc__,
                "constraint_listener --ros-args -p count:=100", args)
    rclpy.init(args=args)
    node = ConstraintListener()
    try:
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        print(
            f"received {len(node.statuses)} status, {len(node.states)} constraint arrays, "
            f"{len(node.bounds)} bound commands"
        )
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
