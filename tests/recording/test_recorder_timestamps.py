"""Each message's MCAP publish time is its source timestamp, its log time the reception time.

Under use_sim_time the reception time is the /clock time; the test sets /clock 1000 s after the
epoch, far from the wall clock, so that swapping or merging the two times cannot pass.
"""

import time

import pytest
import rclpy
from mcap.reader import make_reader
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from rosutil import spin_until
from sensor_msgs.msg import JointState

from controller_pkg.recording import (
    BagWriter,
    ClockHistory,
    MessageDefinitionSource,
    TopicRecorder,
    clock_ns,
    header_stamp_ns,
)
from controller_pkg.ros.executors import make_executor
from controller_pkg.ros.mcap_recorder import McapRecorder, recorder_subscribed, spin_in_batches

SIM_T0 = 1_000_000_000_000  # 1000 s [ns]
STEP = 5_000_000  # 5 ms of sim time per message [ns]
WINDOW = 100_000_000  # publish time within 100 ms after the wall time read before publish [ns]
N = 20


def _tear_down(executor, recorder, talker):
    executor.remove_node(recorder)
    recorder.destroy_node()
    talker.destroy_node()
    executor.shutdown()


@pytest.mark.parametrize("kind", ["events", "single_threaded"])
def test_publish_time_is_source_time_and_log_time_is_sim_clock(kind, ros_context,
                                                               peer_context, tmp_path):
    recorder = McapRecorder(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")),
        Parameter("use_sim_time", value=True), Parameter("stats_period", value=0.0),
        Parameter("topic_regex", value="^/ts/"), Parameter("discovery_period", value=60.0),
        Parameter("expected_topics", value=["/ts/js:sensor_msgs/msg/JointState"])])
    executor = make_executor(kind, ros_context)
    executor.add_node(recorder)
    talker = Node("ts_talker", context=peer_context)
    try:
        assert spin_until(executor, lambda: recorder_subscribed(talker, ["/ts/js", "/clock"]),
                          timeout=20.0)
        clock_pub = talker.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        js_pub = talker.create_publisher(JointState, "/ts/js", QoSProfile(depth=N))
        # the recorder's own /clock subscription and its TimeSource's
        assert spin_until(executor, lambda: js_pub.get_subscription_count() >= 1
                          and clock_pub.get_subscription_count() >= 2, timeout=20.0)
        walls = []
        for k in range(N):
            sim = SIM_T0 + STEP * k
            # again until seen: the first may go out before the recorder's reader has matched
            # the writer (the writer's count says only that the writer matched the reader)
            for _ in range(20):
                clock_pub.publish(Clock(clock=rclpy.time.Time(nanoseconds=sim).to_msg()))
                if spin_until(executor, lambda s=sim: recorder.clock_history.at(time.time_ns())
                              == s, timeout=0.5):
                    break
            else:
                raise AssertionError(f"/clock {k} not seen")
            walls.append(time.time_ns())
            js_pub.publish(JointState(name=["a"], position=[float(k)]))
            assert spin_until(executor, lambda k=k: recorder.written >= k + 1, timeout=10.0)
        recorder.close()
    finally:
        _tear_down(executor, recorder, talker)

    with (tmp_path / "bag" / "bag_0.mcap").open("rb") as f:
        got = [(m.log_time, m.publish_time) for _s, c, m in make_reader(f).iter_messages()
               if c.topic == "/ts/js"]
    assert len(got) == N
    for k, (log_time, publish_time) in enumerate(got):
        assert log_time == SIM_T0 + STEP * k, (k, log_time)
        assert walls[k] <= publish_time <= walls[k] + WINDOW, (k, publish_time - walls[k])


def test_batched_log_time_is_the_clock_at_reception(ros_context, peer_context, tmp_path):
    """As sim_bridge does: state k, then /clock k; state k was received after /clock k-1.

    Everything is queued first, then taken in one batch of the console script's loop. The node's
    ROS clock would give every message of the batch the batch's last /clock (its TimeSource
    keeps one /clock message).
    """
    recorder = McapRecorder(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")),
        Parameter("use_sim_time", value=True), Parameter("stats_period", value=0.0),
        Parameter("topic_regex", value="^/tb/"), Parameter("discovery_period", value=60.0),
        Parameter("expected_topics", value=["/tb/js:sensor_msgs/msg/JointState"])])
    executor = make_executor("events", ros_context)
    executor.add_node(recorder)
    talker = Node("tb_talker", context=peer_context)
    try:
        clock_pub = talker.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        js_pub = talker.create_publisher(JointState, "/tb/js", QoSProfile(depth=N))
        # the recorder's own /clock subscription and its TimeSource's
        assert spin_until(executor, lambda: js_pub.get_subscription_count() >= 1
                          and clock_pub.get_subscription_count() >= 2, timeout=20.0)
        # the clock before the batch, again until seen: the first may go out before the
        # recorder's reader has matched the writer (as in the test above; it was lost once in CI)
        for _ in range(20):
            clock_pub.publish(Clock(clock=rclpy.time.Time(nanoseconds=SIM_T0 - STEP).to_msg()))
            time.sleep(0.2)
            batches = iter([False, True])
            spin_in_batches(executor, lambda b=batches: next(b), 0.001)
            if recorder.clock_history.at(time.time_ns()) == SIM_T0 - STEP:
                break
        assert recorder.clock_history.at(time.time_ns()) == SIM_T0 - STEP
        # The next batch starts with a state: its subscription runs first.
        for k in range(N):
            time.sleep(0.002)
            js_pub.publish(JointState(name=["a"], position=[float(k)]))
            time.sleep(0.002)
            clock_pub.publish(Clock(clock=rclpy.time.Time(nanoseconds=SIM_T0 + STEP * k)
                                    .to_msg()))
        time.sleep(0.5)  # all received, none taken
        batches = iter([False, True])
        spin_in_batches(executor, lambda: next(batches), 0.001)
        assert recorder.written == N, recorder.stats()
        recorder.close()
    finally:
        _tear_down(executor, recorder, talker)

    with (tmp_path / "bag" / "bag_0.mcap").open("rb") as f:
        got = [m.log_time for _s, c, m in make_reader(f).iter_messages(log_time_order=False)
               if c.topic == "/tb/js"]
    assert got == [SIM_T0 + STEP * (k - 1) for k in range(N)]


def test_clock_history_gives_the_clock_last_received():
    history = ClockHistory(capacity=6)
    assert history.at(5) == 0  # before any /clock
    for received, clock in ((10, 100), (20, 200), (15, 150), (30, 300)):  # 15: out of order
        history.add(received, clock)
    assert [history.at(t) for t in (9, 10, 14, 15, 19, 20, 29, 30, 99)] == [
        0, 100, 100, 150, 150, 200, 200, 300, 300]
    for k in range(4, 10):
        history.add(10 * k, 100 * k)
    assert len(history._received) <= 6 and history.at(95) == 900
    from rclpy.serialization import serialize_message

    data = serialize_message(Clock(clock=rclpy.time.Time(nanoseconds=1_234_000_000_567).to_msg()))
    assert clock_ns(data) == 1_234_000_000_567
    history((data, {"received_timestamp": 1000}))
    assert history.at(1000) == 1_234_000_000_567


def _joint_state_bytes():
    from rclpy.serialization import serialize_message

    msg = JointState(name=["a"], position=[1.0])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 5
    return serialize_message(msg)


def test_topic_recorder_times_and_calling_conventions(tmp_path):
    writer = BagWriter(tmp_path / "bag")
    channel = writer.add_topic("/a", MessageDefinitionSource().get("sensor_msgs/msg/JointState"))
    data = _joint_state_bytes()
    info = {"source_timestamp": 111, "received_timestamp": 222}
    wall = TopicRecorder(writer, channel=channel)
    wall(data, info)  # SingleThreadedExecutor: callback(data, info)
    wall((data, info))  # EventsExecutor of rclpy 7.1: callback((data, info))
    TopicRecorder(writer, channel=channel, log_clock=lambda t: t + 111)(data, info)
    TopicRecorder(writer, channel=channel, stamp_of=header_stamp_ns)(data, info)
    writer.close()
    with (tmp_path / "bag" / "bag_0.mcap").open("rb") as f:
        got = [(m.log_time, m.publish_time) for _s, _c, m in make_reader(f).iter_messages(
            log_time_order=False)]
    assert got == [(222, 111), (222, 111), (333, 111), (7_000_000_005, 111)]
    assert wall.received == wall.written == 2


def test_topic_recorder_counts_gaps_in_the_publication_sequence_as_lost(tmp_path):
    writer = BagWriter(tmp_path / "bag")
    recorder = TopicRecorder(writer, channel=writer.add_topic(
        "/a", MessageDefinitionSource().get("sensor_msgs/msg/JointState")))
    for seq in (7, 8, 11, 12, 12, 20):  # joined at 7 (volatile): not a loss; 9, 10, 13-19 lost
        recorder(b"x", {"source_timestamp": 1, "received_timestamp": 2,
                        "publication_sequence_number": seq})
    writer.close()
    assert recorder.lost == 2 + 7
    assert recorder.received == recorder.written == 6


def test_topic_recorder_counts_write_errors_and_stops_when_closed(tmp_path):
    class Failing:
        def write(self, *args):
            raise OSError("disk full")

    errors = []
    recorder = TopicRecorder(Failing(), channel=1, on_write_error=lambda e, n: errors.append(n))
    info = {"source_timestamp": 1, "received_timestamp": 2}
    recorder(b"x", info)
    recorder(b"x", info)
    recorder.closed = True
    recorder(b"x", info)
    assert (recorder.received, recorder.written, recorder.write_errors) == (3, 0, 2)
    assert errors == [1, 2]


def test_callback_signature_asks_rclpy_for_message_info(ros_context, tmp_path):
    node = Node("sig_check", context=ros_context)
    try:
        writer = BagWriter(tmp_path / "bag")
        sub = node.create_subscription(JointState, "/sig_check", TopicRecorder(writer, channel=0),
                                       10, raw=True)
        assert sub._callback_type.name == "WithMessageInfo"
        writer.close()
    finally:
        node.destroy_node()
