"""sensor_msgs/JointState messages with fixed names, serialized by patching a CDR template.

Converting a JointState of 32 names to its C form costs rclpy about 20-40 us a message, every
cycle, for names that never change. The serialized bytes of a template message are made once by
rclpy itself; each message then only has its stamp and arrays written at their byte offsets, and
is published raw (``Publisher.publish(bytes)``). The offsets are found by searching the
template for sentinel values and checked by a round trip through rclpy's deserializer, so any
layout rclpy would produce differently fails at construction, not on the wire.
"""

import struct

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

FIELDS = ("position", "velocity", "effort")


class JointStateSerializer:
    """Serialize JointStates whose names (and which arrays are filled) are fixed.

    Args:
        names: joint names, in the order of the arrays given to :meth:`serialize`.
        fields: the arrays filled, a subset of ("position", "velocity", "effort") in that
            order; the others are empty.
        frame_id: header.frame_id.

    Raises:
        ValueError: unknown fields, or the template's layout could not be located.
    """

    def __init__(self, names, fields=FIELDS, frame_id: str = ""):
        self.names = tuple(names)
        self.fields = tuple(fields)
        if not self.names or any(f not in FIELDS for f in self.fields) \
                or list(self.fields) != [f for f in FIELDS if f in self.fields]:
            raise ValueError(f"fields must be an ordered subset of {FIELDS}, got {fields}")
        n = len(self.names)
        rng = np.random.default_rng(12345)
        sentinels = {f: rng.uniform(1.0, 2.0, n) for f in self.fields}
        msg = JointState()
        msg.header.frame_id = frame_id
        msg.header.stamp.sec, msg.header.stamp.nanosec = 0x1234_5678, 0x0ABC_DEF0
        msg.name = list(self.names)
        for f, values in sentinels.items():
            setattr(msg, f, values.tolist())
        blob = serialize_message(msg)
        self._stamp_offset = blob.find(struct.pack("<iI", 0x1234_5678, 0x0ABC_DEF0))
        self._offsets = [blob.find(sentinels[f].astype("<f8").tobytes()) for f in self.fields]
        if self._stamp_offset < 0 or min(self._offsets, default=0) < 0:
            raise ValueError("JointState layout not found in rclpy's serialization")
        self._template = bytearray(blob)
        self._n = n
        check = deserialize_message(self.serialize(7, 8, *(sentinels[f][::-1]
                                                          for f in self.fields)), JointState)
        ok = (check.header.stamp.sec, check.header.stamp.nanosec) == (7, 8) and \
            tuple(check.name) == self.names and check.header.frame_id == frame_id and all(
                np.array_equal(np.asarray(getattr(check, f)), sentinels[f][::-1])
                for f in self.fields)
        if not ok:
            raise ValueError("JointState template round trip failed")

    def serialize(self, sec: int, nanosec: int, *arrays) -> bytes:
        """CDR bytes of the message stamped (sec, nanosec) with ``arrays`` (one per field).

        Args:
            sec: header.stamp.sec.
            nanosec: header.stamp.nanosec.
            *arrays: one array of len(names) floats per field, in the order of ``fields``.
        """
        buf = self._template
        struct.pack_into("<iI", buf, self._stamp_offset, sec, nanosec)
        n8 = 8 * self._n
        for offset, values in zip(self._offsets, arrays, strict=True):
            data = np.asarray(values, dtype="<f8").tobytes()
            if len(data) != n8:
                raise ValueError(f"expected {self._n} values, got {len(data) // 8}")
            buf[offset:offset + n8] = data
        return bytes(buf)
