"""Republish a bag (rosbag2-layout MCAP) with its original timing.

Run: ``bag_replay --ros-args -p bag:=runs/bag1 -p rate:=2.0 -p loop:=false``.

Messages are published as the recorded serialized bytes (``Publisher.publish(bytes)``), at
``t0 + (log_time - first_log_time) / rate`` on the steady clock, on publishers of the recorded
type with a QoS adapted from the recorded offers (rosbag2's rule). With ``publish_clock``,
``/clock`` carries the bag's log times (the bag's own ``/clock`` is then not replayed).
"""

import sys
import time

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg

from controller_pkg.errors import ConfigurationError
from controller_pkg.recording import (
    BagReader,
    RecordingError,
    adapt_offer_to_recorded_offers,
    message_class,
)
from controller_pkg.ros.command_line import answer_help
from controller_pkg.ros.mcap_recorder import (
    compile_regex,
    qos_from_profile,
    string_array_parameter,
)
from controller_pkg.ros.stop_signals import StopSignals

CLOCK_TOPIC = "/clock"


class BagReplay(Node):
    """Publishes the messages of a bag when they are due; ``finished`` once the bag is done."""

    def __init__(self, **kwargs):
        super().__init__("bag_replay", **kwargs)
        self._declare_parameters()
        p = {name: self.get_parameter(name).value for name in (
            "bag", "rate", "loop", "topic_regex", "exclude_regex", "start_offset",
            "publish_clock", "qos_depth", "wait_for_subscribers", "tick_period")}
        if not p["bag"]:
            raise ConfigurationError("bag", "a bag folder or .mcap file is required")
        self.rate = p["rate"]
        self.loop = p["loop"]
        self.publish_clock = p["publish_clock"]
        self.wait_for_subscribers = p["wait_for_subscribers"]
        topics = string_array_parameter(self, "topics")
        include = compile_regex("topic_regex", p["topic_regex"])
        exclude = compile_regex("exclude_regex", p["exclude_regex"])
        self.reader = BagReader(p["bag"])
        if self.reader.start_ns is None:
            raise ConfigurationError("bag", f"'{p['bag']}' holds no message")
        duration = (self.reader.end_ns - self.reader.start_ns) / 1e9
        if p["start_offset"] > duration:
            raise ConfigurationError(
                "start_offset", f"{p['start_offset']} s is beyond the bag's duration "
                f"[0, {duration:.3f}] s")
        self.start_ns = self.reader.start_ns + int(p["start_offset"] * 1e9)

        def selected(topic: str) -> bool:
            if exclude is not None and exclude.search(topic):
                return False
            if self.publish_clock and topic == CLOCK_TOPIC:
                return False
            if not topics and include is None:
                return True
            return topic in topics or bool(include is not None and include.search(topic))

        self.bag_publishers = {}
        for name, info in sorted(self.reader.topics.items()):
            if not selected(name):
                continue
            try:
                cls = message_class(info.type_name)
            except RecordingError as exc:
                self.get_logger().warning(f"not replaying {name}: {exc}")
                continue
            profile = adapt_offer_to_recorded_offers(info.offered_qos_profiles, p["qos_depth"])
            self.bag_publishers[name] = self.create_publisher(cls, name,
                                                              qos_from_profile(profile))
        self.clock_publisher = (self.create_publisher(ClockMsg, CLOCK_TOPIC, 100)
                                if self.publish_clock else None)
        self.published = 0
        self.loops = 0
        self.finished = False
        self.started = False
        self._last_clock_ns = -1
        self._messages = None
        self._next = None
        self._t0_ns = 0
        self._timer = self.create_timer(p["tick_period"], self.tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"replaying {len(self.bag_publishers)} topics of {self.reader.path} "
            f"({duration:.3f} s, rate {self.rate})")

    def _declare_parameters(self):
        ro = {"read_only": True}
        self.declare_parameter("bag", "", ParameterDescriptor(
            description="bag folder (or .mcap file) to replay", **ro))
        self.declare_parameter("rate", 1.0, ParameterDescriptor(
            description="replay speed factor (2 = twice as fast)",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=100.0)], **ro))
        self.declare_parameter("loop", False, ParameterDescriptor(
            description="start again at the end instead of exiting", **ro))
        self.declare_parameter("topics", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="topics to replay; unset = all (see topic_regex, exclude_regex)", **ro))
        self.declare_parameter("topic_regex", "", ParameterDescriptor(
            description="also replay topics matching this regex; '' = none", **ro))
        self.declare_parameter("exclude_regex", "", ParameterDescriptor(
            description="never replay topics matching this regex; '' = none", **ro))
        self.declare_parameter("start_offset", 0.0, ParameterDescriptor(
            description="skip this much of the bag's beginning [s]",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e7)], **ro))
        self.declare_parameter("publish_clock", False, ParameterDescriptor(
            description="publish /clock from the bag's log times (the bag's /clock is skipped)",
            **ro))
        self.declare_parameter("qos_depth", 100, ParameterDescriptor(
            description="publisher history depth [messages]",
            integer_range=[IntegerRange(from_value=1, to_value=100_000)], **ro))
        self.declare_parameter("wait_for_subscribers", False, ParameterDescriptor(
            description="start only once every replayed topic has a subscriber", **ro))
        self.declare_parameter("tick_period", 0.001, ParameterDescriptor(
            description="period of the publishing timer [s] (timing resolution)",
            floating_point_range=[FloatingPointRange(from_value=1e-4, to_value=0.1)], **ro))

    def _restart(self, now_ns: int):
        self._messages = self.reader.messages(topics=list(self.bag_publishers),
                                              start_ns=self.start_ns)
        self._next = next(self._messages, None)
        self._t0_ns = now_ns

    def _ready(self) -> bool:
        if not self.wait_for_subscribers:
            return True
        pubs = list(self.bag_publishers.values())
        if self.clock_publisher is not None:
            pubs.append(self.clock_publisher)
        return all(p.get_subscription_count() > 0 for p in pubs)

    def tick(self):
        """Publish every message that is due; handle the end of the bag (loop or finish)."""
        if self.finished:
            return
        now = time.monotonic_ns()
        if not self.started:
            if not self._ready():
                return
            self.started = True
            self._restart(now)
        while self._next is not None:
            msg = self._next
            due = self._t0_ns + (msg.log_time_ns - self.start_ns) / self.rate
            if due > now:
                return
            self._publish(msg)
            try:
                self._next = next(self._messages, None)
            except Exception as exc:  # a corrupt record: stop this pass, never crash
                self.get_logger().error(f"bag read failed: {exc}")
                self._next = None
        if self.loop:
            self.loops += 1
            self._restart(now)
        else:
            self.finished = True
            self._timer.cancel()
            self.get_logger().info(f"replay finished: {self.published} messages")

    def _publish(self, msg):
        if self.clock_publisher is not None and msg.log_time_ns > self._last_clock_ns:
            self._last_clock_ns = msg.log_time_ns
            clock = ClockMsg()
            clock.clock.sec, clock.clock.nanosec = divmod(msg.log_time_ns, 1_000_000_000)
            self.clock_publisher.publish(clock)
        try:
            self.bag_publishers[msg.topic].publish(msg.data)
            self.published += 1
        except Exception as exc:
            self.get_logger().error(f"publish on {msg.topic} failed: {exc}")

    def wait_for_acks(self, timeout: float = 1.0):
        """Wait (up to ``timeout`` [s] per publisher) until reliable subscribers got everything."""
        for pub in self.bag_publishers.values():
            if pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                pub.wait_for_all_acked(Duration(seconds=timeout))


def main(args=None):
    """Console script entry point: replay, exit at the end (unless loop) or on SIGINT/SIGTERM."""
    answer_help("bag_replay", __doc__,
                "bag_replay --ros-args -p bag:=runs/bag1 -p rate:=2.0 -p loop:=true", args)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignals()
    try:
        node = BagReplay()
    except (ConfigurationError, RecordingError, ParameterException) as exc:
        rclpy.logging.get_logger("bag_replay").error(f"bad configuration: {exc}")
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop and not node.finished and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
        if node.finished:
            node.wait_for_acks()
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
