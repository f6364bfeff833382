"""Record topics to a rosbag2-layout MCAP bag (profile ros2, ros2msg schemas, cdr messages).

Run: ``mcap_recorder --ros-args -p output:=runs/bag1 [-p topics:="['/imu', '/clock']"]``
or ``--params-file recorder.yaml``. SIGINT/SIGTERM finish the file and write metadata.yaml.

Topics are discovered every ``discovery_period`` [s] (publishers that appear later are picked up),
subscribed raw (the serialized bytes are written as received, never re-encoded) with a QoS
adapted to the publishers' offers, as rosbag2 does. ``expected_topics`` (``"/name:pkg/msg/Type"``)
are subscribed at start-up, before any publisher exists, so that their first message is kept;
a caller waits for :func:`recorder_subscribed` before it starts their publishers. The console
script spins rclpy's EventsExecutor in batches (:func:`spin_in_batches`); each message goes
through a :class:`~controller_pkg.recording.TopicRecorder` (publish time = source timestamp,
log time = reception time).
"""

import json
import re
import sys
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import (
    ParameterException,
    ParameterUninitializedException,
)
from rclpy.executors import Executor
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
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

from controller_pkg.errors import ConfigurationError
from controller_pkg.recording import (
    INFINITE_NS,
    BagWriter,
    ClockHistory,
    DefinitionNotFound,
    ExpectedTopic,
    MessageDefinitionSource,
    QosProfile,
    RecordingError,
    TopicRecorder,
    adapt_request_to_offers,
    clock_ns,
    header_stamp_ns,
    message_class,
    parse_expected_topics,
)
from controller_pkg.recording.bag_writer import COMPRESSIONS
from controller_pkg.ros.command_line import answer_help
from controller_pkg.ros.executors import make_executor
from controller_pkg.ros.stop_signals import StopSignals

NODE_NAME = "mcap_recorder"
EXECUTORS = ("events", "single_threaded")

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
        lost: messages lost before the recorder: gaps in the publishers' sequence numbers
            (exact for a topic with one publisher).
        write_errors: messages that could not be written (I/O error).
        bytes_written: payload bytes written [bytes].
        received_by_topic: ``received`` per topic.
        written_by_topic: ``written`` per topic.
    """

    topics: int
    received: int
    written: int
    lost: int
    write_errors: int
    bytes_written: int
    received_by_topic: Mapping[str, int] = field(default_factory=dict)
    written_by_topic: Mapping[str, int] = field(default_factory=dict)

    @property
    def dropped(self) -> int:
        """Messages received or reported lost but not written."""
        return self.received - self.written + self.lost


class McapRecorder(Node):
    """Subscribes (raw) to the selected topics and writes them to a bag folder."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._declare_parameters()
        p = self._read_parameters()
        self.use_header_stamp = p["use_header_stamp"]
        # Under simulation the log time is the /clock time at reception (ClockHistory).
        self.use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self.clock_history = ClockHistory() if self.use_sim_time else None
        self.qos_depth = p["qos_depth"]
        self.topics = p["topics"]
        self.topic_regex = compile_regex("topic_regex", p["topic_regex"])
        self.exclude_regex = compile_regex("exclude_regex", p["exclude_regex"])
        self.include_hidden = p["include_hidden"]
        self.max_duration = p["max_duration"]
        self.executor_kind = p["executor"]
        self.spin_period = p["spin_period"]
        self.definitions = MessageDefinitionSource()
        self.expected = self._check_expected(p["expected_topics"])
        self.writer = BagWriter(Path(p["output"]), chunk_size=p["chunk_size"],
                                compression=p["compression"])
        self.folder = self.writer.folder
        self._recorded: dict[str, object] = {}
        self._recorders: dict[str, TopicRecorder] = {}
        self._skipped: set[str] = set()
        self._offers: dict[str, list[QosProfile]] = {}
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
        # The log times under sim time. Not the node's ROS clock: its TimeSource keeps one /clock
        # message (depth 1), so a batch would read the batch's last /clock for all its messages.
        # Best effort matches every /clock publisher; the depth holds the /clock of a batch. The
        # EventsExecutor runs the callbacks in arrival order, so a message's /clock is in the
        # history when it is written (test_batched_log_time_is_the_clock_at_reception).
        self._clock_sub = (self.create_subscription(
            ClockMsg, "/clock", self.clock_history, QoSProfile(
                depth=self.qos_depth, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
            if self.clock_history is not None else None)
        for topic in self.expected.values():
            self._subscribe_expected(topic)
        if self.expected:
            self.get_logger().info(
                f"subscribed up front to {len(self.expected)} expected topics: "
                f"{', '.join(self.expected)}")
        # A late publisher's first message is recorded once its writer has matched the
        # recorder's reader: a caller can wait for the counts (JSON) before that publisher sends.
        self.create_service(Trigger, "~/matched", self._on_matched)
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
        self.declare_parameter("expected_topics", Parameter.Type.STRING_ARRAY,
                               ParameterDescriptor(
            description="'/topic:pkg/msg/Type' entries subscribed at start-up, before any "
                        "publisher exists (reliable, volatile, depth qos_depth); recorded in "
                        "addition to the other selection", **ro))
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
        self.declare_parameter("executor", "events", ParameterDescriptor(
            description=f"executor of the console script, one of {list(EXECUTORS)} (events: "
                        "rclpy's EventsExecutor, about 10x less overhead per message)", **ro))
        self.declare_parameter("spin_period", 0.25, ParameterDescriptor(
            description="the console script wakes this often and writes every message queued "
                        "meanwhile [s] (a wake-up costs about 30 us of CPU); 0 = a wake-up per "
                        "message. Keep qos_depth above spin_period x the fastest topic's rate",
            floating_point_range=fp(0.0, 1.0), **ro))

    def _read_parameters(self) -> dict:
        names = ["output", "topic_regex", "exclude_regex", "include_hidden", "discovery_period",
                 "qos_depth", "chunk_size", "flush_period", "compression", "use_header_stamp",
                 "max_duration", "stats_period", "executor", "spin_period"]
        p = {name: self.get_parameter(name).value for name in names}
        p["topics"] = string_array_parameter(self, "topics")
        p["expected_topics"] = parse_expected_topics(
            string_array_parameter(self, "expected_topics"))
        if p["compression"] not in COMPRESSIONS:
            raise ConfigurationError(
                "compression", f"'{p['compression']}' not one of {sorted(COMPRESSIONS)}")
        if p["executor"] not in EXECUTORS:
            raise ConfigurationError(
                "executor", f"'{p['executor']}' not one of {list(EXECUTORS)}")
        if not p["output"]:
            p["output"] = datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        bad = [t for t in p["topics"] if not t.startswith("/")]
        if bad:
            raise ConfigurationError("topics", f"names must be absolute (start with '/'): {bad}")
        return p

    def _check_expected(self, topics: Iterable[ExpectedTopic]) -> dict[str, ExpectedTopic]:
        """The expected topics by name, each type checked (importable, definition found).

        Raises:
            ConfigurationError: an unknown type, or a topic that exclude_regex excludes.
        """
        expected = {}
        for topic in topics:
            if self.exclude_regex is not None and self.exclude_regex.search(topic.name):
                raise ConfigurationError("expected_topics", f"'{topic.name}' is excluded by "
                                         f"exclude_regex '{self.exclude_regex.pattern}'")
            try:
                message_class(topic.type_name)
                self.definitions.get(topic.type_name)
            except DefinitionNotFound as exc:
                raise ConfigurationError(
                    "expected_topics", f"'{topic.name}:{topic.type_name}': unknown message "
                    f"type ({exc})") from exc
            expected[topic.name] = topic
        return expected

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
            if topic in self.expected:
                expected = self.expected[topic].type_name
                if expected not in types and topic not in self._skipped:
                    self._skipped.add(topic)
                    self.get_logger().warning(
                        f"{topic} is expected as {expected} but the graph has {types}: "
                        "publishers of another type do not match, their messages are lost")
                continue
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

    def _open_channel(self, topic: str, type_name: str) -> int:
        """Register the topic's channel, with the QoS offers of its publishers known now."""
        definition = self.definitions.get(type_name)
        infos = self.get_publishers_info_by_topic(topic)
        offers = [profile_from_qos(i.qos_profile) for i in infos]
        type_hash = str(infos[0].topic_type_hash) if infos else ""
        if not type_hash.startswith("RIHS01_") or set(type_hash[7:]) <= {"0"}:
            type_hash = definition.type_hash
        self._offers[topic] = offers
        return self.writer.add_topic(topic, definition, tuple(offers), type_hash)

    def _on_write_error(self, exc: Exception, count: int):
        if count % 100 == 1:  # log once per 100
            self.get_logger().error(f"write failed ({count} so far on this topic): {exc}")

    def _stamp_of(self, topic: str, definition):
        """Where the log time is read from the message itself, or None."""
        if definition.has_header and self.use_header_stamp:
            return header_stamp_ns
        if self.clock_history is not None and topic == "/clock" \
                and definition.type_name == "rosgraph_msgs/msg/Clock":
            return clock_ns  # its own time: the history's copy may come microseconds later
        return None

    def _topic_recorder(self, topic: str, type_name: str, channel: int | None) -> TopicRecorder:
        definition = self.definitions.get(type_name)
        return TopicRecorder(
            self.writer, channel=channel,
            open_channel=lambda: self._open_channel(topic, type_name),
            log_clock=self.clock_history.at if self.clock_history is not None else None,
            stamp_of=self._stamp_of(topic, definition),
            on_write_error=self._on_write_error)

    def _create_subscription(self, topic: str, type_name: str, qos: QoSProfile,
                             recorder: TopicRecorder):
        # No message-lost event handler: with rclpy 7.1's EventsExecutor and Fast DDS 2.14, taking
        # that event while the reception thread reports a loss deadlocks the recorder (main
        # thread blocked in DataReaderImpl::get_sample_lost_status). Losses are counted from the
        # publication sequence numbers instead (TopicRecorder.lost).
        sub = self.create_subscription(message_class(type_name), topic, recorder, qos, raw=True)
        self._recorded[topic] = sub
        self._recorders[topic] = recorder

    def _subscribe(self, topic: str, type_name: str):
        infos = self.get_publishers_info_by_topic(topic)
        if not infos:
            return  # only subscribers so far; the offered QoS is unknown until a publisher
        message_class(type_name)  # fails before a channel is registered
        request = adapt_request_to_offers(
            [profile_from_qos(i.qos_profile) for i in infos], self.qos_depth)
        channel = self._open_channel(topic, type_name)
        self._create_subscription(topic, type_name, qos_from_profile(request),
                                  self._topic_recorder(topic, type_name, channel))
        self.get_logger().info(
            f"recording {topic} [{type_name}] ({request.reliability}, "
            f"{request.durability}, depth {request.depth})")

    def _subscribe_expected(self, topic: ExpectedTopic):
        """Subscribe before any publisher: reliable, volatile; the channel opens at message 1."""
        request = QosProfile(history="keep_last", depth=self.qos_depth,
                             reliability="reliable", durability="volatile")
        self._create_subscription(topic.name, topic.type_name, qos_from_profile(request),
                                  self._topic_recorder(topic.name, topic.type_name, None))

    def subscribed_topics(self) -> list[str]:
        """The topics subscribed so far (expected ones from the start)."""
        return list(self._recorded)

    def matched_publishers(self) -> dict[str, int]:
        """Publishers matched by each recorded topic's subscription (reader side)."""
        return {topic: sub.get_publisher_count() for topic, sub in self._recorded.items()}

    def _on_matched(self, _request, response):
        response.success = True
        response.message = json.dumps(self.matched_publishers())
        return response

    # Housekeeping.

    @property
    def lost(self) -> int:
        """Messages lost before the recorder (gaps in the publication sequence numbers)."""
        return sum(r.lost for r in self._recorders.values())

    @property
    def received(self) -> int:
        """Messages taken from the subscriptions so far."""
        return sum(r.received for r in self._recorders.values())

    @property
    def written(self) -> int:
        """Messages written so far."""
        return sum(r.written for r in self._recorders.values())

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
        recorders = self._recorders
        return RecorderStats(
            topics=len(self._recorded), received=self.received, written=self.written,
            lost=self.lost, write_errors=sum(r.write_errors for r in recorders.values()),
            bytes_written=self.writer.bytes_written,
            received_by_topic={t: r.received for t, r in recorders.items()},
            written_by_topic={t: r.written for t, r in recorders.items()})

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
        for recorder in self._recorders.values():
            recorder.closed = True
        for sub in self._recorded.values():
            self.destroy_subscription(sub)
        for topic in self.expected.values():
            if self._recorders[topic.name].channel is None:  # never published: count 0
                try:
                    self._open_channel(topic.name, topic.type_name)
                except Exception as exc:
                    self.get_logger().warning(f"cannot list {topic.name} in the bag: {exc}")
        s = self.stats()
        try:
            path = self.writer.close(custom_data={
                "recorder_received": str(s.received), "recorder_written": str(s.written),
                "recorder_lost": str(s.lost), "recorder_write_errors": str(s.write_errors),
                "recorder_received_by_topic": json.dumps(dict(s.received_by_topic)),
            })
            self.get_logger().info(f"bag finished: {path.parent} ({s.written} messages)")
        except RecordingError as exc:
            self.get_logger().error(str(exc))
        self.log_stats()

    def destroy_node(self):
        """Finish the bag, then destroy the node."""
        self.close()
        return super().destroy_node()


def recorder_subscribed(node: Node, topics: Iterable[str],
                        recorder_name: str = NODE_NAME) -> bool:
    """True when the graph ``node`` sees shows a subscription of the recorder on every topic.

    A caller (e.g. a scenario runner) waits for this before it creates the publishers of
    ``expected_topics``: from then on their first message reaches the bag.

    Args:
        node: any node of the caller (its view of the graph is used).
        topics: absolute topic names.
        recorder_name: the recorder's node name.
    """
    return all(any(i.node_name == recorder_name for i in node.get_subscriptions_info_by_topic(t))
               for t in topics)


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


def spin_in_batches(executor, until, period: float):
    """Spin until ``until()`` holds, waking every ``period`` [s] to run what queued meanwhile.

    A wake-up per message costs more than the message (about 30 us of CPU on a small VM): the
    thread sleeps, the middleware queues the messages (in the subscriptions' history, depth
    ``qos_depth``), and one spin of the EventsExecutor runs every queued callback. With a
    ``SingleThreadedExecutor`` or ``period`` 0: ``spin_once`` in a loop, a wake-up per callback.
    ``EventsExecutor.spin()`` (no timeout) of rclpy 7.1 stalls after a few events; the timed
    spin used here does not.

    Args:
        executor: the executor holding the recorder.
        until: stop condition, checked once per batch.
        period: batch period [s].
    """
    if period <= 0 or isinstance(executor, Executor):
        while not until():
            executor.spin_once(timeout_sec=0.1)
        return
    never = Future()
    while not until():
        time.sleep(period)
        executor.spin_until_future_complete(never, timeout_sec=0.0)


def main(args=None):
    """Console script entry point: record until SIGINT/SIGTERM (or max_duration)."""
    answer_help("mcap_recorder", __doc__,
                "mcap_recorder --ros-args -p output:=runs/bag1 "
                "-p topics:=\"['/imu', '/clock']\"", args)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopSignals()
    try:
        node = McapRecorder()
    except (ConfigurationError, RecordingError, ParameterException) as exc:
        rclpy.logging.get_logger(NODE_NAME).error(f"bad configuration: {exc}")
        rclpy.try_shutdown()
        return 2
    executor = make_executor(node.executor_kind, node.context)
    executor.add_node(node)
    try:
        spin_in_batches(executor, lambda: bool(stop) or node.done or not rclpy.ok(),
                        node.spin_period)
        if rclpy.ok():
            drain(executor, node)
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
