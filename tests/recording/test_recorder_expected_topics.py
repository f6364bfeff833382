"""expected_topics: subscribed before any publisher, a late publisher's first message is kept."""

import json
import os
import shutil
import subprocess
import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosbags.highlevel import AnyReader
from rosutil import spin_until
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from controller_pkg.errors import ConfigurationError
from controller_pkg.recording import ExpectedTopic, parse_expected_topics
from controller_pkg.ros.executors import make_executor
from controller_pkg.ros.mcap_recorder import McapRecorder, recorder_subscribed

N = 30


def test_first_message_of_a_late_publisher_is_recorded(ros_context, peer_context, tmp_path):
    # Discovery is slowed to 60 s: only the up-front subscription can record /late/cmd; the
    # control topic /late/other (same publisher, same timing, found by discovery only) loses
    # its first messages, which shows that the test can tell the two apart.
    recorder = McapRecorder(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")), Parameter("stats_period", value=0.0),
        Parameter("discovery_period", value=60.0), Parameter("topic_regex", value="^/late/"),
        Parameter("expected_topics", value=["/late/cmd:sensor_msgs/msg/JointState",
                                            "/late/never : sensor_msgs/msg/JointState"])])
    executor = make_executor("events", ros_context)
    executor.add_node(recorder)
    node = Node("late_publisher", context=peer_context)
    try:
        assert set(recorder.subscribed_topics()) == {"/late/cmd", "/late/never"}
        # What run_scenario waits for before it starts the publisher's process.
        assert spin_until(executor, lambda: recorder_subscribed(node, ["/late/cmd",
                                                                       "/late/never"]),
                          timeout=20.0)
        assert not recorder_subscribed(node, ["/late/other"])
        cmd = node.create_publisher(JointState, "/late/cmd", QoSProfile(depth=N))
        other = node.create_publisher(JointState, "/late/other", QoSProfile(depth=N))
        for k in range(N):  # at once, without waiting for any match
            cmd.publish(JointState(name=["a"], position=[float(k)]))
            other.publish(JointState(name=["a"], position=[float(k)]))
        assert spin_until(executor, lambda: recorder.written >= N, timeout=20.0), \
            recorder.stats()
        recorder.close()
    finally:
        executor.remove_node(recorder)
        recorder.destroy_node()
        node.destroy_node()
        executor.shutdown()

    with AnyReader([tmp_path / "bag"]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if c.topic == "/late/cmd"]
        got = [reader.deserialize(raw, c.msgtype).position[0]
               for c, _t, raw in reader.messages(connections=conns)]
        offered = conns[0].ext.offered_qos_profiles
    assert got == [float(k) for k in range(N)]
    assert offered and offered[0].reliability.name == "RELIABLE"  # offers known at message 1
    assert counts.get("/late/never") == 0  # listed, with no message
    assert "/late/other" not in counts


def test_matched_service_counts_the_publishers_each_subscription_matched(
        ros_context, peer_context, tmp_path):
    recorder = McapRecorder(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")), Parameter("stats_period", value=0.0),
        Parameter("discovery_period", value=60.0), Parameter("topic_regex", value="^/m/"),
        Parameter("expected_topics", value=["/m/cmd:sensor_msgs/msg/JointState"])])
    rec_exec = make_executor("events", ros_context)
    rec_exec.add_node(recorder)
    node = Node("matched_caller", context=peer_context)
    caller = SingleThreadedExecutor(context=peer_context)
    caller.add_node(node)
    client = node.create_client(Trigger, "/mcap_recorder/matched")

    def matched():
        future = client.call_async(Trigger.Request())
        deadline = time.monotonic() + 10.0
        while not future.done() and time.monotonic() < deadline:
            rec_exec.spin_once(timeout_sec=0.01)
            caller.spin_once(timeout_sec=0.01)
        return json.loads(future.result().message)

    try:
        assert spin_until(caller, client.service_is_ready, timeout=20.0)
        assert matched() == {"/m/cmd": 0}
        node.create_publisher(JointState, "/m/cmd", QoSProfile(depth=10))
        deadline = time.monotonic() + 20.0
        while matched()["/m/cmd"] < 1 and time.monotonic() < deadline:
            pass
        assert matched() == {"/m/cmd": 1}
    finally:
        rec_exec.remove_node(recorder)
        recorder.destroy_node()
        rec_exec.shutdown()
        caller.remove_node(node)
        node.destroy_node()
        caller.shutdown()


@pytest.mark.parametrize("entry, words", [
    ("/joint_commands", "not of the form"),
    ("joint_commands:sensor_msgs/msg/JointState", "not an absolute topic name"),
    ("/joint commands:sensor_msgs/msg/JointState", "not an absolute topic name"),
    ("/joint_commands/:sensor_msgs/msg/JointState", "not an absolute topic name"),
    ("/joint_commands:", "not of the form"),
    ("/joint_commands:JointState", "not a message type name"),
    ("/joint_commands:sensor_msgs/JointState", "write the type in full"),
])
def test_bad_entries_are_refused_with_the_parameter_and_entry_named(entry, words):
    with pytest.raises(ConfigurationError) as info:
        parse_expected_topics([entry])
    assert info.value.parameter == "expected_topics"
    assert words in str(info.value) and entry.strip() in str(info.value)


def test_entries_parse_and_a_topic_appears_once():
    assert parse_expected_topics([" /a/b : pkg_1/msg/Type2 ", "/c:x/msg/Y"]) == (
        ExpectedTopic("/a/b", "pkg_1/msg/Type2"), ExpectedTopic("/c", "x/msg/Y"))
    with pytest.raises(ConfigurationError, match="'/a' is listed twice"):
        parse_expected_topics(["/a:x/msg/Y", "/a:x/msg/Z"])


@pytest.mark.parametrize("params, words", [
    ({"expected_topics": ["/a:no_such_pkg/msg/Nothing"]}, "unknown message type"),
    ({"expected_topics": ["/a:sensor_msgs/msg/Nothing"]}, "unknown message type"),
    ({"expected_topics": ["/a:sensor_msgs/msg/JointState"], "exclude_regex": "^/a$"},
     "excluded by exclude_regex"),
])
def test_node_refuses_unknown_types_and_excluded_topics(ros_context, tmp_path, params, words):
    overrides = [Parameter("output", value=str(tmp_path / "bag"))]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    with pytest.raises(ConfigurationError, match=words) as info:
        McapRecorder(context=ros_context, parameter_overrides=overrides)
    assert info.value.parameter == "expected_topics"
    assert not (tmp_path / "bag").exists()  # refused before the bag is created


def test_console_script_exits_2_on_a_bad_entry(tmp_path):
    exe = shutil.which("mcap_recorder")
    assert exe, "mcap_recorder not on PATH: run scripts/setup.sh and source ros_ws/env.sh"
    proc = subprocess.run(
        [exe, "--ros-args", "-p", f"output:={tmp_path / 'bag'}",
         "-p", "expected_topics:=['/joint_commands']"],
        check=False, env=os.environ.copy(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "expected_topics: '/joint_commands' is not of the form" in proc.stdout + proc.stderr
