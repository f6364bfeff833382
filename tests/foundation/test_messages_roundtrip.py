"""Every constraint_msgs type survives a publish/subscribe round trip between two nodes."""

import math

import pytest
from rclpy.node import Node
from rosutil import spin_until

from constraint_msgs.msg import (
    BoundCommand,
    ConstraintState,
    ConstraintStateArray,
    ControllerStatus,
)


def sample_state(i: int) -> ConstraintState:
    return ConstraintState(
        name=f"row_{i}", geometry="distance", formulation="adaptive_gains", active=i % 2 == 0,
        h=0.01 * i - 0.005, hd=-0.2 * i, bound=0.06, bound_rate=-0.01, kp=123.5 + i,
        kv=22.25, safety_margin=0.04,
    )


def sample_array() -> ConstraintStateArray:
    msg = ConstraintStateArray(states=[sample_state(i) for i in range(3)])
    msg.header.frame_id = "world"
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_000_000
    return msg


def sample_status() -> ControllerStatus:
    msg = ControllerStatus(
        qp_status=ControllerStatus.QP_PRIMAL_INFEASIBLE, qp_status_text="primal infeasible",
        iterations=17, estimate_time_us=41.5, build_time_us=210.25, solve_time_us=305.0,
        total_time_us=556.75, qp_failures=3, missed_deadlines=2, cycle_count=2**40 + 7,
    )
    msg.header.stamp.sec = 99
    return msg


SAMPLES = [
    (ConstraintState, sample_state(5)),
    (ConstraintStateArray, sample_array()),
    (ControllerStatus, sample_status()),
    (BoundCommand, BoundCommand(constraint_name="elbow_l_waist", row=1, bound=0.08, rate=0.02)),
]


@pytest.mark.parametrize(("msg_type", "sample"), SAMPLES, ids=[t.__name__ for t, _ in SAMPLES])
def test_round_trip_between_two_nodes(ros_context, executor, msg_type, sample):
    talker = Node("talker", context=ros_context)
    listener = Node("listener", context=ros_context)
    executor.add_node(talker)
    executor.add_node(listener)
    received = []
    topic = f"/test/{msg_type.__name__}"
    listener.create_subscription(msg_type, topic, received.append, 10)
    pub = talker.create_publisher(msg_type, topic, 10)

    assert spin_until(executor, lambda: pub.get_subscription_count() > 0, timeout=5.0)
    pub.publish(sample)
    assert spin_until(executor, lambda: received, timeout=5.0), f"no {msg_type.__name__} arrived"
    assert received[0] == sample
    assert received[0] is not sample


def test_bound_command_defaults():
    msg = BoundCommand()
    assert msg.row == -1
    assert msg.rate == 0.0


def test_status_codes_are_distinct():
    codes = [getattr(ControllerStatus, n) for n in dir(ControllerStatus) if n.startswith("QP_")]
    assert len(codes) == len(set(codes)) >= 5
    assert not math.isnan(sample_status().total_time_us)
