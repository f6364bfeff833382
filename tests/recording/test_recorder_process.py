"""The recorder as a process: SIGINT/SIGTERM finish a readable bag; no drops at the stream rate."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosbags.highlevel import AnyReader
from rosutil import spin_until
from sensor_msgs.msg import JointState

from controller_pkg.ros.executors import make_executor
from controller_pkg.ros.mcap_recorder import McapRecorder, drain, spin_in_batches

HERE = Path(__file__).resolve().parent


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_finishes_a_readable_bag(sig, executor, ros_context, tmp_path):
    exe = shutil.which("mcap_recorder")
    assert exe, "mcap_recorder not on PATH: run scripts/setup.sh and source ros_ws/env.sh"
    bag = tmp_path / "sigbag"
    # A spin period far longer than the test: the messages still queued when the signal comes
    # are written by the drain at the end, or the count below fails.
    proc = subprocess.Popen(
        [exe, "--ros-args", "-p", f"output:={bag}", "-p", "topic_regex:=^/sig/",
         "-p", "discovery_period:=0.1", "-p", "spin_period:=1.0"],
        env=os.environ.copy(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        node = Node("sig_talker", context=ros_context)
        executor.add_node(node)
        pub = node.create_publisher(JointState, "/sig/js", QoSProfile(depth=100))
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout=20.0)
        for k in range(50):
            pub.publish(JointState(name=["a"], position=[float(k)]))
        assert pub.wait_for_all_acked(Duration(seconds=5.0))
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert (bag / "metadata.yaml").is_file(), out
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/sig/js"]
        got = [reader.deserialize(raw, c.msgtype).position[0]
               for c, _t, raw in reader.messages(connections=conns)]
    assert got == [float(k) for k in range(50)]


def test_no_drops_at_stream_rate(ros_context, tmp_path):
    """8 controller-like topics at 200 Hz for 2 s from another process: all written.

    The console script's loop: EventsExecutor, batches of spin_period, drain at the end.
    """
    recorder = McapRecorder(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")),
        Parameter("topic_regex", value="^/stream/"), Parameter("discovery_period", value=0.1),
        Parameter("stats_period", value=0.0)])
    executor = make_executor(recorder.executor_kind, ros_context)
    executor.add_node(recorder)
    proc = subprocess.Popen([sys.executable, str(HERE / "stream_publisher.py"), "200", "400"],
                            env=os.environ.copy(), stdout=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60.0
    try:
        spin_in_batches(executor, lambda: proc.poll() is not None
                        or time.monotonic() > deadline, recorder.spin_period)
        assert proc.poll() is not None, "the publisher did not finish in 60 s"
        drain(executor, recorder)
    finally:
        if proc.poll() is None:
            proc.kill()
        executor.remove_node(recorder)
    report = json.loads(proc.stdout.read().strip().splitlines()[-1])
    recorder.close()
    stats = recorder.stats()
    assert stats.topics == 8
    assert report["sent"] == 3200
    assert stats.written == stats.received == report["sent"], stats
    assert stats.lost == 0 and stats.write_errors == 0
    assert all(n == 400 for n in recorder.writer.counts().values())
    assert all(n == 400 for n in stats.received_by_topic.values())
    recorder.destroy_node()
    executor.shutdown()
