"""Publish a controller-like stream (8 topics) at a fixed rate, from its own process.

Usage: python stream_publisher.py RATE_HZ TICKS [PREFIX [DEPTH]] — waits until every topic has a
subscriber, prints a JSON line {"start": true} as it starts, publishes TICKS ticks of all topics
at RATE_HZ, waits for the acknowledgements and prints a JSON line
{"sent": N, "elapsed": s, "topics": [...]}. DEPTH: publisher history depth (keep-last, reliable;
default 100): a subscriber that does not acknowledge DEPTH messages in time loses the oldest.
"""

import json
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from constraint_msgs.msg import ConstraintState, ConstraintStateArray, ControllerStatus

JOINTS = [f"joint_{i}" for i in range(32)]


def messages(prefix: str):
    """(topic, type, factory(k)) of the stream."""
    def joint_state(k):
        m = JointState(name=JOINTS, position=[0.001 * k] * 32, velocity=[0.1] * 32,
                       effort=[1.0] * 32)
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(5_000_000 * k, 1_000_000_000)
        m.header.frame_id = str(k)
        return m

    def imu(k):
        m = Imu()
        m.header.frame_id = str(k)
        m.orientation.w = 1.0
        return m

    def clock(k):
        m = Clock()
        m.clock.sec, m.clock.nanosec = divmod(5_000_000 * k, 1_000_000_000)
        return m

    def odom(k):
        m = Odometry()
        m.header.frame_id = str(k)
        m.pose.pose.position.x = 0.001 * k
        return m

    def constraints(k):
        m = ConstraintStateArray()
        m.header.frame_id = str(k)
        m.states = [ConstraintState(name=f"row{i}", geometry="distance",
                                    formulation="adaptive_gains", h=0.01 * i, kp=float(k))
                    for i in range(10)]
        return m

    def status(k):
        return ControllerStatus(qp_status_text="solved", cycle_count=k)

    def pose(k):
        m = PoseStamped()
        m.header.frame_id = str(k)
        return m

    p = prefix
    return [
        (f"{p}/joint_states", JointState, joint_state),
        (f"{p}/imu", Imu, imu),
        (f"{p}/clock", Clock, clock),
        (f"{p}/joint_commands", JointState, joint_state),
        (f"{p}/sim/ground_truth", Odometry, odom),
        (f"{p}/controller/constraints", ConstraintStateArray, constraints),
        (f"{p}/controller/status", ControllerStatus, status),
        (f"{p}/controller/targets/hand", PoseStamped, pose),
    ]


def main():
    """Publish the stream, print what was sent."""
    rate, ticks = float(sys.argv[1]), int(sys.argv[2])
    prefix = sys.argv[3] if len(sys.argv) > 3 else "/stream"
    depth = int(sys.argv[4]) if len(sys.argv) > 4 else 100
    rclpy.init()
    node = Node("stream_publisher")
    stream = messages(prefix)
    pubs = [(node.create_publisher(cls, topic, QoSProfile(depth=depth)), make)
            for topic, cls, make in stream]
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not all(
                p.get_subscription_count() > 0 for p, _ in pubs):
            time.sleep(0.01)
        # Pre-build the messages so that the publishing loop is not limited by Python.
        prebuilt = [[make(k) for k in range(min(ticks, 200))] for _, make in pubs]
        period = 1.0 / rate
        print(json.dumps({"start": True}), flush=True)
        t0 = time.monotonic()
        for k in range(ticks):
            target = t0 + k * period
            while (delay := target - time.monotonic()) > 0:
                time.sleep(min(delay, 0.001))
            for (pub, _), msgs in zip(pubs, prebuilt, strict=True):
                pub.publish(msgs[k % len(msgs)])
        elapsed = time.monotonic() - t0
        for pub, _ in pubs:
            pub.wait_for_all_acked(Duration(seconds=5.0))
        print(json.dumps({"sent": ticks * len(pubs), "elapsed": elapsed,
                          "topics": [t for t, _, _ in stream]}), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
