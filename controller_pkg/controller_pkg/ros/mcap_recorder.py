"""Record topics to a rosbag2-layout MCAP bag (profile ros2, ros2msg schemas, cdr messages).

Run: ``mcap_recorder --ros-args -p output:=runs/bag1 [-p topics:="['/imu', '/clock']"]``
or ``--params-file recorder.yaml``. SIGINT/SIGTERM finish the file and write metadata.yaml.

Topics are discovered every ``discovery_period`` [s] (publishers that appear later are picked up),
subscribed raw (the serialized bytes are written as received, never re-encoded) with a QoS
adapted to the publishers' offers, as rosbag2 does.
"""

import functools
import re
import signal
import sys
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import (
    ParameterException,
    ParameterUninitializedException,
)
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions

from controller_pkg.errors import ConfigurationError
from controller_pkg.recording import (
    INFINITE_NS,
    BagWriter,
    MessageDefinitionSource,
    QosProfile,
    RecordingError,
    adapt_request_to_offers,
    header_stamp_ns,
    message_class,
)
from controller_pkg.recording.bag_writer import COMPRESSIONS

_HISTORY = {"keep_last": HistoryPolicy.KEEP_LAST, "keep_all": HistoryPolicy.KEEP_ALL,
            "system_default": HistoryPolicy.SYSTEM_DEFAULT}
_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE,
                "best_effort": ReliabilityPolicy.BEST_EFFORT,
                "system_default": ReliabilityPolicy.SYSTEM_DEFAULT}
_DURABILITY = {"volatile": DurabilityPolicy.VOLATILE,
               "transient_local": DurabilityPolicy.TRANSIENT_LOCAL,
               "system_default": DurabilityPolicy.SYSTEM_DEFAULT}
_LIVELINESS = {"automatic": LivelinessPolicy.AUTOMATIC,
               "manual_by_topic": LivelinessPolicy.MANUAL_BY_TOPIC,
               "system_default": LivelinessPolicy.SYSTEM_DEFAULT}


def _name(policy) -> str:
    return policy.name.lower() if policy is not None else "unknown"


def profile_from_qos(qos: QoSProfile) -> QosProfile:
    """The library's :class:`QosProfile` of an rclpy ``QoSProfile`` (e.g. a publisher's offer)."""
    return QosProfile(
        history=_name(qos.history), depth=int(qos.depth or 0),
        reliability=_name(qos.reliability), durability=_name(qos.durability),
        deadline_ns=int(qos.deadline.nanoseconds), lifespan_ns=int(qos.lifespan.nanoseconds),
        liveliness=_name(qos.liveliness),
        liveliness_lease_duration_ns=int(qos.liveliness_lease_duration.nanoseconds),
        avoid_ros_namespace_conventions=bool(qos.avoid_ros_namespace_conventions),
    )


def qos_from_profile(profile: QosProfile) -> QoSProfile:
    """An rclpy ``QoSProfile`` from a library profile; unknown policies become defaults."""
    qos = QoSProfile(
        history=_HISTORY.get(profile.history, HistoryPolicy.KEEP_LAST),
        depth=max(int(profile.depth), 1),
        reliability=_RELIABILITY.get(profile.reliability, ReliabilityPolicy.RELIABLE),
        durability=_DURABILITY.get(profile.durability, DurabilityPolicy.VOLATILE),
        liveliness=_LIVELINESS.get(profile.liveliness, LivelinessPolicy.SYSTEM_DEFAULT),
    )
    for attr in ("deadline", "lifespan", "liveliness_lease_duration"):
        ns = getattr(profile, f"{attr}_ns")
        if 0 < ns < INFINITE_NS:
            setattr(qos, attr, Duration(nanoseconds=ns))
    return qos


def string_array_parameter(node: Node, name: str) -> list[str]:
    """Value of a STRING_ARRAY parameter declared without default ([] when not set)."""
    try:
        value = node.get_parameter(name).value
    except ParameterUninitializedException:
        return []
    return [str(v) for v in (value or []) if str(v)]


def compile_regex(parameter: str, pattern: str):
    """Compile a regex parameter; "" gives None.

    Raises:
        ConfigurationError: the pattern does not compile.
    """
    if not pattern:
        return None
    try:
        return re.compile(pattern)
    except re.error as exc:
        raise ConfigurationError(parameter, f"'{pattern}' is not a valid regular expression "
                                 f"({exc})") from exc


@dataclass(frozen=True)
class RecorderStats:
    """Counters of a recorder.

    Attributes:
        topics: topics subscribed.
        received: messages taken from the subscriptions.
        written: messages written to the bag.
        lost: messages the middleware reported lost (message-lost events).
        write_errors: messages that could not be written (I/O error).
        bytes_written: payload bytes written [bytes].
    """

    topics: int
    received: int
    written: int
    lost: int
    write_errors: int
    bytes_written: int

    @property
    def dropped(self) -> int:
        """Messages received or reported lost but not written."""
        return self.received - self.written + self.lost


class McapRecorder(Node):
    """Subscribes (raw) to the selected topics and writes them to a bag folder."""

    def __init__(self, **kwargs):
        super().__init__("mcap_recorder", **kwargs)
        self._declare_parameters()
        p = self._read_parameters()
        self.use_header_stamp = p["use_header_stamp"]
        # Under simulation the log time is the /clock time of reception.
        self.use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self.qos_depth = p["qos_depth"]
        self.topics = p["topics"]
        self.topic_regex = compile_regex("topic_regex", p["topic_regex"])
        self.exclude_regex = compile_regex("exclude_regex", p["exclude_regex"])
        self.include_hidden = p["include_hidden"]
        self.max_duration = p["max_duration"]
        self.definitions = MessageDefinitionSource()
        self.writer = BagWriter(Path(p["output"]), chunk_size=p["chunk_size"],
                                compression=p["compression"])
        self.folder = self.writer.folder
        self._recorded: dict[str, object] = {}
        self._skipped: set[str] = set()
        self._offers: dict[str, list[QosProfile]] = {}
        self.received = 0
        self.written = 0
        self.lost = 0
        self.write_errors = 0
        self.closed = False
        self.started = time.monotonic()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # Wall (steady) timers: under use_sim_time, /clock may not run yet.
        self._discovery_timer = self.create_timer(p["discovery_period"], self.discover,
                                                  clock=steady)
        self._flush_timer = (self.create_timer(p["flush_period"], self.flush, clock=steady)
                             if p["flush_period"] > 0 else None)
        self._stats_timer = (self.create_timer(p["stats_period"], self.log_stats, clock=steady)
                             if p["stats_period"] > 0 else None)
        self.get_logger().info(f"recording to {self.writer.path}")
        self.discover()

    def _declare_parameters(self):
        def fp(lo, hi):
            return [FloatingPointRange(from_value=lo, to_value=hi)]

        def ip(lo, hi):
            return [IntegerRange(from_value=lo, to_value=hi)]

        ro = {"read_only": True}
        self.declare_parameter("output", "", ParameterDescriptor(
            description="bag folder to create (must not exist or be empty); '' = "
                        "rosbag2_YYYY_MM_DD-HH_MM_SS in the working directory", **ro))
        self.declare_parameter("topics", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="topics to record; unset = all (see topic_regex, exclude_regex)", **ro))
        self.declare_parameter("topic_regex", "", ParameterDescriptor(
            description="also record topics matching this regex (re.search); '' = none", **ro))
        self.declare_parameter("exclude_regex", "", ParameterDescriptor(
            description="never record topics matching this regex; '' = none", **ro))
        self.declare_parameter("include_hidden", False, ParameterDescriptor(
            description="record hidden topics (a name part starting with '_')", **ro))
        self.declare_parameter("discovery_period", 0.5, ParameterDescriptor(
            description="period of topic discovery [s]", floating_point_range=fp(0.05, 60.0),
            **ro))
        self.declare_parameter("qos_depth", 1000, ParameterDescriptor(
            description="subscription queue depth [messages] (keep-last)",
            integer_range=ip(1, 100_000), **ro))
        self.declare_parameter("chunk_size", 1 << 20, ParameterDescriptor(
            description="MCAP chunk size [bytes]; a crash loses at most the last chunk",
            integer_range=ip(4096, 1 << 30), **ro))
        self.declare_parameter("flush_period", 1.0, ParameterDescriptor(
            description="close the chunk in progress at least this often [s]; 0 = only when "
                        "full (bounds what a crash loses, in time)",
            floating_point_range=fp(0.0, 3600.0), **ro))
        self.declare_parameter("compression", "none", ParameterDescriptor(
            description=f"chunk compression, one of {sorted(COMPRESSIONS)}", **ro))
        self.declare_parameter("use_header_stamp", False, ParameterDescriptor(
            description="log time = header.stamp for types whose first field is a Header "
                        "(others: receive time)", **ro))
        self.declare_parameter("max_duration", 0.0, ParameterDescriptor(
            description="stop recording after this wall time [s]; 0 = until SIGINT/SIGTERM",
            floating_point_range=fp(0.0, 1e7), **ro))
        self.declare_parameter("stats_period", 10.0, ParameterDescriptor(
            description="log the counters this often [s]; 0 = only at the end",
            floating_point_range=fp(0.0, 3600.0), **ro))

    def _read_parameters(self) -> dict:
        names = ["output", "topic_regex", "exclude_regex", "include_hidden", "discovery_period",
                 "qos_depth", "chunk_size", "flush_period", "compression", "use_header_stamp",
                 "max_duration", "stats_period"]
        p = {name: self.get_parameter(name).value for name in names}
        p["topics"] = string_array_parameter(self, "topics")
        if p["compression"] not in COMPRESSIONS:
            raise ConfigurationError(
                "compression", f"'{p['compression']}' not one of {sorted(COMPRESSIONS)}")
        if not p["output"]:
            p["output"] = datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        bad = [t for t in p["topics"] if not t.startswith("/")]
        if bad:
            raise ConfigurationError("topics", f"names must be absolute (start with '/'): {bad}")
        return p

    # Topic selection and discovery.

    def wanted(self, topic: str) -> bool:
        """True when ``topic`` passes the topics / topic_regex / exclude_regex filters."""
        if self.exclude_regex is not None and self.exclude_regex.search(topic):
            return False
        if not self.topics and self.topic_regex is None:
            return self.include_hidden or not any(
                part.startswith("_") for part in topic.split("/"))
        return topic in self.topics or bool(
            self.topic_regex is not None and self.topic_regex.search(topic))

    def _skip(self, topic: str, why: str):
        if topic not in self._skipped:
            self._skipped.add(topic)
            self.get_logger().warning(f"not recording {topic}: {why}")

    def discover(self):
        """Subscribe to the wanted topics that have publishers and are not recorded yet."""
        if self.closed:
            return
        try:
            names_and_types = self.get_topic_names_and_types()
        except Exception as exc:  # graph query failed: try again next period
            self.get_logger().warning(f"topic discovery failed: {exc}")
            return
        for topic, types in names_and_types:
            if topic in self._recorded or not self.wanted(topic):
                continue
            if len(types) != 1:
                self._skip(topic, f"several types {types}")
                continue
            try:
                self._subscribe(topic, types[0])
            except RecordingError as exc:
                self._skip(topic, str(exc))
            except Exception as exc:
                self._skip(topic, f"{type(exc).__name__}: {exc}")

    def _subscribe(self, topic: str, type_name: str):
        infos = self.get_publishers_info_by_topic(topic)
        if not infos:
            return  # only subscribers so far; the offered QoS is unknown until a publisher
        definition = self.definitions.get(type_name)
        cls = message_class(type_name)
        offers = [profile_from_qos(i.qos_profile) for i in infos]
        type_hash = str(infos[0].topic_type_hash)
        if not type_hash.startswith("RIHS01_") or set(type_hash[7:]) <= {"0"}:
            type_hash = definition.type_hash
        request = adapt_request_to_offers(offers, self.qos_depth)
        channel = self.writer.add_topic(topic, definition, tuple(offers), type_hash)
        callback = functools.partial(self._on_message, channel,
                                     definition.has_header and self.use_header_stamp)
        qos = qos_from_profile(request)
        try:
            sub = self.create_subscription(
                cls, topic, callback, qos, raw=True,
                event_callbacks=SubscriptionEventCallbacks(message_lost=self._on_lost))
        except Exception:  # the rmw may not support message-lost events
            sub = self.create_subscription(cls, topic, callback, qos, raw=True)
        self._recorded[topic] = sub
        self._offers[topic] = offers
        self.get_logger().info(
            f"recording {topic} [{type_name}] ({request.reliability}, "
            f"{request.durability}, depth {request.depth})")

    # The write path: a few microseconds per message.

    def _on_message(self, channel: int, header_stamp: bool, data: bytes, info: dict):
        self.received += 1
        if self.closed:
            return
        if self.use_sim_time:
            log_time = self.get_clock().now().nanoseconds
        else:
            log_time = info.get("received_timestamp") or time.time_ns()
        if header_stamp:
            log_time = header_stamp_ns(data) or log_time
        try:
            self.writer.write(channel, log_time, data, info.get("source_timestamp") or log_time)
            self.written += 1
        except Exception as exc:  # disk full, ...: count, log once per 100, keep running
            self.write_errors += 1
            if self.write_errors % 100 == 1:
                self.get_logger().error(f"write failed ({self.write_errors} so far): {exc}")

    def _on_lost(self, event):
        self.lost += int(getattr(event, "total_count_change", 0))

    # Housekeeping.

    def flush(self):
        """Close the chunk in progress so that a crash cannot lose it."""
        if not self.closed:
            try:
                self.writer.flush()
            except OSError as exc:
                self.get_logger().error(f"flush failed: {exc}")

    @property
    def done(self) -> bool:
        """True once ``max_duration`` [s] has passed (never when it is 0)."""
        return 0 < self.max_duration <= time.monotonic() - self.started

    def stats(self) -> RecorderStats:
        """The counters so far."""
        return RecorderStats(topics=len(self._recorded), received=self.received,
                             written=self.written, lost=self.lost,
                             write_errors=self.write_errors,
                             bytes_written=self.writer.bytes_written)

    def log_stats(self):
        """Log the counters."""
        s = self.stats()
        self.get_logger().info(
            f"{s.topics} topics, received {s.received}, written {s.written}, lost {s.lost}, "
            f"write errors {s.write_errors}, {s.bytes_written / 1e6:.1f} MB")

    def close(self):
        """Stop recording, finish the MCAP file and write metadata.yaml (idempotent)."""
        if self.closed:
            return
        self.closed = True
        for sub in self._recorded.values():
            self.destroy_subscription(sub)
        s = self.stats()
        try:
            path = self.writer.close(custom_data={
                "recorder_received": str(s.received), "recorder_written": str(s.written),
                "recorder_lost": str(s.lost), "recorder_write_errors": str(s.write_errors),
            })
            self.get_logger().info(f"bag finished: {path.parent} ({s.written} messages)")
        except RecordingError as exc:
            self.get_logger().error(str(exc))
        self.log_stats()

    def destroy_node(self):
        """Finish the bag, then destroy the node."""
        self.close()
        return super().destroy_node()


def drain(executor, node: McapRecorder, timeout: float = 1.0, idle_spins: int = 3):
    """Take the messages still queued in the subscriptions before the bag is finished.

    Spins until ``idle_spins`` consecutive spins brought no message, or ``timeout`` [s].
    """
    deadline = time.monotonic() + timeout
    idle = 0
    while idle < idle_spins and time.monotonic() < deadline:
        before = node.received
        executor.spin_once(timeout_sec=0.01)
        idle = idle + 1 if node.received == before else 0


def main(args=None):
    """Console script entry point: record until SIGINT/SIGTERM (or max_duration)."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []

    def request_stop(signum, _frame):
        stop.append(signum)

    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        node = McapRecorder()
    except (ConfigurationError, RecordingError, ParameterException) as exc:
        rclpy.logging.get_logger("mcap_recorder").error(f"bad configuration: {exc}")
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop and not node.done and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
        if rclpy.ok():
            drain(executor, node)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
