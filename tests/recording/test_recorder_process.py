"""The recorder as a process: SIGTERM finishes a readable bag; no drops at the stream rate."""

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosbags.highlevel import AnyReader
from rosutil import spin_until
from sensor_msgs.msg import JointState

from controller_pkg.ros.mcap_recorder import McapRecorder, drain

HERE = Path(__file__).resolve().parent


def test_sigterm_finishes_a_readable_bag(executor, ros_context, tmp_path):
    exe = shutil.which("mcap_recorder")
    assert exe, "mcap_recorder not on PATH: run scripts/setup.sh and source ros_ws/env.sh"
    bag = tmp_path / "sigbag"
    proc = subprocess.Popen(
        [exe, "--ros-args", "-p", f"output:={bag}", "-p", "topic_regex:=^/sig/",
         "-p", "discovery_period:=0.1"],
        env=os.environ.copy(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        node = Node("sig_talker", context=ros_context)
        executor.add_node(node)
        pub = node.create_publisher(JointState, "/sig/js", QoSProfile(depth=100))
        assert spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout=20.0)
        for k in range(50):
            pub.publish(JointState(name=["a"], position=[float(k)]))
        assert pub.wait_for_all_acked(Duration(seconds=5.0))
        proc.send_signal(signal.SIGTERM)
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


def test_no_drops_at_stream_rate(executor, ros_context, tmp_path):
    """8 controller-like topics at 200 Hz for 2 s from another process: all written."""
    recorder = McapRecorder(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")),
        Parameter("topic_regex", value="^/stream/"), Parameter("discovery_period", value=0.1),
        Parameter("stats_period", value=0.0)])
    executor.add_node(recorder)
    proc = subprocess.Popen([sys.executable, str(HERE / "stream_publisher.py"), "200", "400"],
                            env=os.environ.copy(), stdout=subprocess.PIPE, text=True)
    try:
        assert spin_until(executor, lambda: proc.poll() is not None, timeout=60.0)
        drain(executor, recorder)
    finally:
        if proc.poll() is None:
            proc.kill()
    report = json.loads(proc.stdout.read().strip().splitlines()[-1])
    recorder.close()
    stats = recorder.stats()
    assert stats.topics == 8
    assert report["sent"] == 3200
    assert stats.written == stats.received == report["sent"], stats
    assert stats.lost == 0 and stats.write_errors == 0
    assert all(n == 400 for n in recorder.writer.counts().values())
