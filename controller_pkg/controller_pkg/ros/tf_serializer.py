"""tf2_msgs/TFMessage of fixed frames, serialized by patching a CDR template.

/tf carries one TransformStamped per link (60 for JVRC-1); building them as rclpy messages
costs about 1 ms. As for JointStates (:mod:`controller_pkg.ros.joint_state_serializer`), the
CDR bytes of a template made once by rclpy are patched: each transform's 7 doubles
(translation xyz, rotation xyzw) and stamp are written at their byte offsets, found by sentinel
values and checked by a round trip through rclpy's deserializer at construction.
"""

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.serialization import deserialize_message, serialize_message

from tf2_msgs.msg import TFMessage


class TfSerializer:
    """Serialize TFMessages of a fixed list of ``parent -> child`` transforms.

    Args:
        parent: frame_id of every transform (e.g. ``world``).
        children: child_frame_id of each transform, in the order of the poses given.

    Raises:
        ValueError: no children, or the template's layout could not be located.
    """

    def __init__(self, parent: str, children):
        self.children = tuple(children)
        k = len(self.children)
        if not k:
            raise ValueError("a TFMessage needs at least one child frame")
        rng = np.random.default_rng(54321)
        sentinel = rng.uniform(1.0, 2.0, (k, 7))
        stamps = [(0x1234_0000 + i, 0x0ABC_0000 + i) for i in range(k)]
        blob = serialize_message(self._message(parent, sentinel, stamps))
        self._buf = np.frombuffer(bytearray(blob), dtype=np.uint8).copy()
        value_at, stamp_at = [], []
        for i in range(k):
            value_at.append(blob.find(sentinel[i].astype("<f8").tobytes()))
            stamp_at.append(blob.find(np.array(stamps[i], dtype="<u4").tobytes()))
        if min(value_at) < 0 or min(stamp_at) < 0:
            raise ValueError("TFMessage layout not found in rclpy's serialization")
        self._values = (np.array(value_at)[:, None] + np.arange(56)).ravel()
        self._stamps = (np.array(stamp_at)[:, None] + np.arange(8)).ravel()
        check = deserialize_message(self.serialize(7, 8, sentinel[::-1, :3], sentinel[::-1, 3:]),
                                    TFMessage)
        ok = len(check.transforms) == k and all(
            (t.header.stamp.sec, t.header.stamp.nanosec) == (7, 8)
            and t.header.frame_id == parent and t.child_frame_id == child
            and np.array_equal(_values(t), expected)
            for t, child, expected in zip(check.transforms, self.children, sentinel[::-1],
                                          strict=True))
        if not ok:
            raise ValueError("TFMessage template round trip failed")

    def _message(self, parent: str, values: np.ndarray, stamps) -> TFMessage:
        msg = TFMessage()
        for child, v, (sec, nanosec) in zip(self.children, values, stamps, strict=True):
            t = TransformStamped()
            t.header.frame_id, t.child_frame_id = parent, child
            t.header.stamp.sec, t.header.stamp.nanosec = sec, nanosec
            tr, rot = t.transform.translation, t.transform.rotation
            tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w = (float(x) for x in v)
            msg.transforms.append(t)
        return msg

    def serialize(self, sec: int, nanosec: int, positions, orientations) -> bytes:
        """CDR bytes of the message, every transform stamped (sec, nanosec).

        Args:
            sec: header.stamp.sec.
            nanosec: header.stamp.nanosec.
            positions: translations in [m], shape (k, 3), in the order of ``children``.
            orientations: rotations, quaternions xyzw, shape (k, 4).
        """
        values = np.hstack([positions, orientations]).astype("<f8")
        if values.shape != (len(self.children), 7):
            raise ValueError(f"expected poses of {len(self.children)} frames, got "
                             f"{values.shape[0]}")
        buf = self._buf
        buf[self._values] = values.view(np.uint8).ravel()
        stamp = np.concatenate([np.array([sec], "<i4").view(np.uint8),
                                np.array([nanosec], "<u4").view(np.uint8)])
        buf[self._stamps] = np.tile(stamp, len(self.children))
        return buf.tobytes()


def _values(t: TransformStamped) -> np.ndarray:
    tr, rot = t.transform.translation, t.transform.rotation
    return np.array([tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w])
