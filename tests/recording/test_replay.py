"""A replayed bag reaches a subscriber complete, in order, with the rate factor applied."""

import time

from bag_samples import clock_cdr, joint_state_cdr
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from rosutil import spin_until
from sensor_msgs.msg import JointState

from controller_pkg.recording import BagWriter, MessageDefinitionSource, QosProfile
from controller_pkg.ros.bag_replay import BagReplay

T0 = 1_700_000_000_000_000_000
N = 101  # 100 Hz over 1 s


def write_bag(folder):
    """A 1 s bag: /replay/js at 100 Hz (position[0] = sequence number) and /clock."""
    defs = MessageDefinitionSource()
    writer = BagWriter(folder, chunk_size=4096)
    js = writer.add_topic("/replay/js", defs.get("sensor_msgs/msg/JointState"),
                          (QosProfile(reliability="reliable"),))
    clock = writer.add_topic("/clock", defs.get("rosgraph_msgs/msg/Clock"),
                             (QosProfile(reliability="reliable"),))
    for k in range(N):
        t = T0 + 10_000_000 * k
        writer.write(js, t, joint_state_cdr(k, t))
        writer.write(clock, t, clock_cdr(t))
    writer.close()


def replay(executor, ros_context, bag, **params):
    """Replay with params; return (sequence numbers received, first-to-last time [s], node)."""
    expected = params.pop("expected", N)
    overrides = [Parameter("bag", value=str(bag)), Parameter("wait_for_subscribers", value=True)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    node = BagReplay(context=ros_context, parameter_overrides=overrides)
    sub_node = Node("replay_listener", context=ros_context)
    got, times, clocks = [], [], []

    def on_js(msg):
        got.append(int(msg.position[0]))
        times.append(time.monotonic())

    sub_node.create_subscription(JointState, "/replay/js", on_js, QoSProfile(depth=500))
    sub_node.create_subscription(Clock, "/clock", clocks.append, QoSProfile(depth=500))
    executor.add_node(node)
    executor.add_node(sub_node)
    assert spin_until(executor, lambda: node.finished, timeout=10.0)
    spin_until(executor, lambda: len(got) >= expected and len(clocks) >= expected, timeout=3.0)
    return got, times[-1] - times[0] if times else 0.0, clocks, node


def test_replay_complete_in_order_at_rate(executor, ros_context, tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag)
    got, span, clocks, node = replay(executor, ros_context, bag, rate=2.0)
    assert got == list(range(N)), "replay lost, duplicated or reordered messages"
    assert node.published == 2 * N
    # 1 s of bag at rate 2: 0.5 s; ignoring timing would take a few ms, rate 1 would take 1 s.
    assert 0.4 <= span <= 0.8, span
    assert len(clocks) == N  # the bag's own /clock is replayed too


def test_replay_offset_filter_and_clock(executor, ros_context, tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag)
    got, span, clocks, _ = replay(executor, ros_context, bag, rate=4.0, start_offset=0.5,
                                  topics=["/replay/js"], publish_clock=True, expected=51)
    assert got == list(range(50, N))
    assert 0.08 <= span <= 0.3, span  # 0.5 s of bag at rate 4: 0.125 s
    # /clock comes from the replay (one per distinct log time), not from the bag.
    stamps = [c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in clocks]
    assert stamps == [T0 + 10_000_000 * k for k in range(50, N)]
