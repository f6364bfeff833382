"""rosgraph_msgs/Clock as CDR bytes, for ``Publisher.publish(bytes)``.

The simulator publishes /clock every control period; rclpy's conversion of the message object
is about 5 % of the simulator's time in the loop (py-spy), for two integers. The message is
plain little-endian CDR: the 4-byte encapsulation header, then ``clock.sec`` (int32) and
``clock.nanosec`` (uint32); the tests compare with rclpy's serialisation.
"""

import struct

_CLOCK = struct.Struct("<4siI")
_CDR_LE = b"\x00\x01\x00\x00"


def clock_message(sec: int, nanosec: int) -> bytes:
    """CDR bytes of a rosgraph_msgs/Clock of time (sec [s], nanosec [ns])."""
    return _CLOCK.pack(_CDR_LE, sec, nanosec)
