"""The simulator's /clock bytes are rclpy's serialisation of the same Clock, and decode to it."""

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from controller_pkg.ros.clock_cdr import clock_message


@pytest.mark.parametrize(("sec", "nanosec"), [(0, 0), (1, 5_000_000), (123456, 999_999_999),
                                              (-2, 7), (2**31 - 1, 2**32 - 1)])
def test_clock_bytes_are_rclpys(sec, nanosec):
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = sec, nanosec
    data = clock_message(sec, nanosec)
    assert data == serialize_message(msg)
    back = deserialize_message(data, Clock)
    assert (back.clock.sec, back.clock.nanosec) == (sec, nanosec)
