"""A publisher in another process reaches a subscriber in the test over DDS (loopback)."""

import os
import shutil
import subprocess

from rclpy.node import Node
from rosutil import spin_until

from constraint_msgs.msg import BoundCommand, ConstraintStateArray, ControllerStatus


def test_talker_process_reaches_test_subscriber(ros_context, executor):
    exe = shutil.which("constraint_talker")
    assert exe, "constraint_talker not on PATH: is ros_ws/env.sh sourced?"
    node = Node("subprocess_listener", context=ros_context)
    executor.add_node(node)
    got = {"states": [], "status": [], "bounds": []}
    node.create_subscription(ConstraintStateArray, "/controller/constraints",
                             got["states"].append, 50)
    node.create_subscription(ControllerStatus, "/controller/status", got["status"].append, 50)
    node.create_subscription(BoundCommand, "/controller/bounds", got["bounds"].append, 50)

    proc = subprocess.Popen(
        [exe, "--ros-args", "-p", "rate_hz:=50.0", "-p", "count:=0"],
        env=os.environ.copy(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
    )
    try:
        ok = spin_until(executor, lambda: all(len(v) >= 10 for v in got.values()), timeout=20.0)
        assert ok, f"received {[len(v) for v in got.values()]} messages; talker alive: " \
                   f"{proc.poll() is None}"
    finally:
        proc.terminate()
        proc.wait(timeout=10)

    # The talker's values follow its tick number: check content, order and continuity.
    cycles = [m.cycle_count for m in got["status"]]
    assert cycles == sorted(cycles)
    assert cycles[-1] - cycles[0] == len(cycles) - 1, "messages lost or duplicated on loopback"
    state = got["states"][0].states[0]
    assert state.name == "elbow_r_waist"
    assert state.geometry == "distance"
    assert state.safety_margin == 0.04
    assert got["bounds"][1].bound - got["bounds"][0].bound > 0.0
