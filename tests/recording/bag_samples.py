"""Sample messages of several types whose values follow a sequence number, for bag tests."""

import functools
import math

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from constraint_msgs.msg import ConstraintState, ConstraintStateArray

TOPICS = {
    "/rec/constraints": ConstraintStateArray,
    "/rec/joint_states": JointState,
    "/rec/odom": Odometry,
    "/rec/clock": Clock,
}


def stamp(k: int) -> Time:
    """Stamp of sample k: 1000 s + 5 ms per sample."""
    ns = 1_000_000_000_000 + 5_000_000 * k
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def sample(topic: str, k: int):
    """Message number k of a topic of TOPICS."""
    if topic == "/rec/constraints":
        msg = ConstraintStateArray()
        msg.header.stamp = stamp(k)
        msg.header.frame_id = f"world{k}"
        msg.states = [
            ConstraintState(name=f"row{i}", geometry="distance", formulation="adaptive_gains",
                            active=(k + i) % 2 == 0, h=0.01 * k + i, hd=-0.5 * k, bound=0.06,
                            bound_rate=0.0, kp=float(k), kv=2.0 + i, safety_margin=0.04)
            for i in range(3)
        ]
        return msg
    if topic == "/rec/joint_states":
        msg = JointState()
        msg.header.stamp = stamp(k)
        msg.name = ["j0", "j1", "j2"]
        msg.position = [math.sin(0.1 * k), float(k), -1.5]
        msg.velocity = [0.5 * k, 0.0, 1e-3]
        msg.effort = []
        return msg
    if topic == "/rec/odom":
        msg = Odometry()
        msg.header.stamp = stamp(k)
        msg.header.frame_id = "odom"
        msg.child_frame_id = "base"
        msg.pose.pose.position.x = 0.001 * k
        msg.pose.pose.orientation.w = 1.0
        msg.pose.covariance[0] = float(k)
        msg.twist.twist.angular.z = -0.25 * k
        return msg
    if topic == "/rec/clock":
        return Clock(clock=stamp(k))
    raise KeyError(topic)


def seq_of(topic: str, decoded) -> int:
    """The sequence number k of a message decoded by rosbags (or rclpy)."""
    if topic == "/rec/clock":
        t = decoded.clock
    else:
        t = decoded.header.stamp
    return round((t.sec * 1_000_000_000 + t.nanosec - 1_000_000_000_000) / 5_000_000)


def assert_same(topic: str, decoded, k: int):
    """Check the values of a message decoded by rosbags against sample k."""
    want = sample(topic, k)
    assert seq_of(topic, decoded) == k
    if topic == "/rec/constraints":
        assert decoded.header.frame_id == want.header.frame_id
        assert len(decoded.states) == 3
        for got, exp in zip(decoded.states, want.states, strict=True):
            for field in ("name", "geometry", "formulation", "active", "h", "hd", "bound",
                          "bound_rate", "kp", "kv", "safety_margin"):
                assert getattr(got, field) == getattr(exp, field), field
    elif topic == "/rec/joint_states":
        assert list(decoded.name) == list(want.name)
        assert list(decoded.position) == list(want.position)
        assert list(decoded.velocity) == list(want.velocity)
        assert len(decoded.effort) == 0
    elif topic == "/rec/odom":
        assert decoded.child_frame_id == "base"
        assert decoded.pose.pose.position.x == want.pose.pose.position.x
        assert decoded.pose.pose.orientation.w == 1.0
        assert decoded.pose.covariance[0] == float(k)
        assert decoded.twist.twist.angular.z == want.twist.twist.angular.z


@functools.cache
def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def joint_state_cdr(k: int, t_ns: int = 0) -> bytes:
    """CDR bytes of a JointState (position = [k, 0.5]) by rosbags' encoder.

    rclpy's ``serialize_message`` leaves uninitialised padding and 8 trailing bytes that
    rosbags refuses ("CDR message size mismatch"); DDS payloads (what the recorder writes) are
    exact, so bags built for tests use an exact encoder too.
    """
    import numpy as np

    ts = _typestore()
    t = ts.types
    msg = t["sensor_msgs/msg/JointState"](
        header=t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000,
                                                   nanosec=t_ns % 1_000_000_000),
            frame_id=""),
        name=["a", "b"], position=np.array([float(k), 0.5]), velocity=np.array([], float),
        effort=np.array([], float))
    return bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def clock_cdr(t_ns: int) -> bytes:
    """CDR bytes of a rosgraph_msgs/Clock by rosbags' encoder."""
    ts = _typestore()
    t = ts.types
    msg = t["rosgraph_msgs/msg/Clock"](clock=t["builtin_interfaces/msg/Time"](
        sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000))
    return bytes(ts.serialize_cdr(msg, "rosgraph_msgs/msg/Clock"))
