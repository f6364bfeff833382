"""Messages whose only changing fields are the stamp and some doubles, serialized by patching.

rclpy's conversion of an Imu (three covariance arrays) or an Odometry (two 36-element ones)
costs 40-50 us a message, every cycle, for a few values that change. As for
:class:`~controller_pkg.ros.joint_state_serializer.JointStateSerializer`, rclpy serializes a
template once, with sentinel values in the fields that change; their byte offsets are found in
the bytes and checked by a round trip through rclpy's deserializer, and each message then only
has its stamp and values written there (published raw, ``Publisher.publish(bytes)``).
"""

import struct
from collections.abc import Sequence

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

_ORIGIN = 4  # CDR alignment is relative to the end of the 4-byte encapsulation header
_STAMP = struct.Struct("<iI")
_STAMP_SENTINEL = (0x1234_5678, 0x0ABC_DEF0)


def _field(msg, path: str):
    *parents, name = path.split(".")
    for part in parents:
        msg = getattr(msg, part, None)
    return msg, name


class FloatFieldTemplate:
    """Serialize copies of ``template`` that differ in header.stamp and ``fields`` only.

    Args:
        template: a message with a ``header``; every field but the stamp and ``fields`` keeps
            the value it has here (frame ids, covariances).
        fields: dotted paths of float64 fields (``"pose.pose.position.x"``), in the order of
            the values given to :meth:`serialize`.

    Raises:
        ValueError: a field is not a float64 field, or the layout could not be located.
    """

    def __init__(self, template, fields: Sequence[str]):
        self.fields = tuple(fields)
        msg = deserialize_message(serialize_message(template), type(template))  # a copy
        sentinels = np.random.default_rng(54321).uniform(1.0, 2.0, len(self.fields))
        for path, value in zip(self.fields, sentinels, strict=True):
            parent, name = _field(msg, path)
            if not isinstance(getattr(parent, name, None), float):
                raise ValueError(f"{type(template).__name__}: {path} is not a float64 field")
            setattr(parent, name, float(value))
        msg.header.stamp.sec, msg.header.stamp.nanosec = _STAMP_SENTINEL
        blob = bytearray(serialize_message(msg))
        self._stamp_offset = blob.find(_STAMP.pack(*_STAMP_SENTINEL))
        offsets = np.array([blob.find(struct.pack("<d", v)) for v in sentinels])
        if self._stamp_offset < 0 or np.any(offsets < 0) or np.any((offsets - _ORIGIN) % 8):
            raise ValueError(f"{type(template).__name__}: fields {self.fields} not located "
                             "in rclpy's serialization")
        self._buffer = blob
        self._doubles = np.frombuffer(blob, "<f8", (len(blob) - _ORIGIN) // 8, _ORIGIN)
        self._index = (offsets - _ORIGIN) // 8
        self._template = template
        check = deserialize_message(self.serialize(7, 8, sentinels[::-1]), type(template))
        expected = deserialize_message(serialize_message(template), type(template))
        for path, value in zip(self.fields, sentinels[::-1], strict=True):
            parent, name = _field(expected, path)
            setattr(parent, name, float(value))
        expected.header.stamp.sec, expected.header.stamp.nanosec = 7, 8
        if check != expected:
            raise ValueError(f"{type(template).__name__}: template round trip failed")

    def serialize(self, sec: int, nanosec: int, values) -> bytes:
        """CDR bytes of the message stamped (sec, nanosec) with ``values``, one per field."""
        _STAMP.pack_into(self._buffer, self._stamp_offset, sec, nanosec)
        self._doubles[self._index] = values
        return bytes(self._buffer)


#: The changing fields of sensor_msgs/Imu: orientation xyzw, angular velocity, acceleration.
IMU_FIELDS = (*(f"orientation.{c}" for c in "xyzw"),
              *(f"angular_velocity.{c}" for c in "xyz"),
              *(f"linear_acceleration.{c}" for c in "xyz"))

#: The changing fields of nav_msgs/Odometry: position, orientation xyzw, linear and angular
#: velocity.
ODOMETRY_FIELDS = (*(f"pose.pose.position.{c}" for c in "xyz"),
                   *(f"pose.pose.orientation.{c}" for c in "xyzw"),
                   *(f"twist.twist.linear.{c}" for c in "xyz"),
                   *(f"twist.twist.angular.{c}" for c in "xyz"))
