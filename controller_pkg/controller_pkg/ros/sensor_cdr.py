r"""The two sensor messages of the control loop read straight from their CDR bytes.

rclpy turns a received sensor_msgs/JointState of 32 names into Python objects in about 30 us
and an Imu, with its three covariance arrays, in about 45 us (more on a cold cache), on the
critical path of every cycle, for fields the controller then copies into numpy arrays anyway.
Subscribed raw (``create_subscription(..., raw=True)``), the bytes are read here: the stamp and
the arrays with ``struct`` and ``numpy.frombuffer``, the names only when they differ from the
previous message's (their bytes are compared, not decoded).

The layout is plain little-endian CDR (XCDR1, what rmw_fastrtps writes): a 4-byte
encapsulation header, then each field aligned to its size relative to the end of that header,
a string as ``uint32`` length (terminating NUL included) and its bytes, a sequence as
``uint32`` count and its elements. A message whose fields run past its end
raises :class:`~controller_pkg.ros.conversions.MessageError` (bytes past the fields are
ignored: rclpy's own serialisation leaves some); the tests compare with rclpy's deserialisation.
"""

import struct
from typing import NamedTuple

import numpy as np

from controller_pkg.ros.conversions import MessageError

_ORIGIN = 4  # CDR alignment is relative to the end of the encapsulation header
_LITTLE_ENDIAN = (b"\x00\x01", b"\x00\x03")  # CDR_LE, PL_CDR_LE
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


def _align(offset: int, size: int) -> int:
    return _ORIGIN + -(-(offset - _ORIGIN) // size) * size


def _header(data: bytes) -> tuple[int, int, int]:
    """(sec, nanosec, offset after header.frame_id)."""
    if len(data) < 16 or data[:2] not in _LITTLE_ENDIAN:
        raise MessageError(f"not a little-endian CDR message ({len(data)} bytes)")
    sec, nanosec = _STAMP.unpack_from(data, 4)
    (length,) = _U32.unpack_from(data, 12)
    end = 16 + length
    if end > len(data):
        raise MessageError("header.frame_id runs past the end of the message")
    return sec, nanosec, end


class JointStateSample(NamedTuple):
    """The fields of a sensor_msgs/JointState the loop uses.

    Attributes:
        sec: header.stamp.sec.
        nanosec: header.stamp.nanosec.
        name: joint names.
        position: positions, shape (len(position),).
        velocity: velocities, possibly empty.
        effort: efforts, possibly empty.
    """

    sec: int
    nanosec: int
    name: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    @property
    def stamp_ns(self) -> int:
        """header.stamp in [ns]."""
        return self.sec * 1_000_000_000 + self.nanosec


class JointStateReader:
    """Reads sensor_msgs/JointState CDR bytes; the names are decoded once while they repeat."""

    def __init__(self):
        self._names_bytes = b""
        self._names: tuple[str, ...] = ()

    def read(self, data: bytes) -> JointStateSample:
        """The sample of one message.

        Raises:
            MessageError: the bytes are not a JointState (truncated, bad lengths).
        """
        try:
            return self._read(data)
        except (struct.error, ValueError, UnicodeDecodeError) as exc:
            if isinstance(exc, MessageError):
                raise
            raise MessageError(f"joint_states: malformed CDR ({exc})") from None

    def _read(self, data: bytes) -> JointStateSample:
        sec, nanosec, p = _header(data)
        start = _align(p, 4)
        known = self._names_bytes
        if known and data[start:start + len(known)] == known:
            p = start + len(known)  # the names of the last message: not walked again
        else:
            p = self._read_names(data, start)
        arrays = []
        for _ in range(3):
            p = _align(p, 4)
            (n,) = _U32.unpack_from(data, p)
            p += 4
            if n:
                p = _align(p, 8)
            arrays.append(np.frombuffer(data, "<f8", n, p).astype(float))
            p += 8 * n
        if p > len(data):
            raise MessageError(f"joint_states: {len(data)} bytes, the fields end at {p}")
        return JointStateSample(sec, nanosec, self._names, *arrays)

    def _read_names(self, data: bytes, start: int) -> int:
        (count,) = _U32.unpack_from(data, start)
        p, names = start + 4, []
        for _ in range(count):
            p = _align(p, 4)
            (length,) = _U32.unpack_from(data, p)
            if length == 0 or p + 4 + length > len(data):
                raise MessageError("joint_states.name runs past the end of the message")
            names.append(data[p + 4:p + 3 + length].decode())
            p += 4 + length
        self._names, self._names_bytes = tuple(names), data[start:p]
        return p


class ImuSample(NamedTuple):
    """The fields of a sensor_msgs/Imu the loop uses.

    Attributes:
        sec: header.stamp.sec.
        nanosec: header.stamp.nanosec.
        orientation_xyzw: quaternion, shape (4,).
        angular_velocity: gyro in [rad/s], shape (3,).
        linear_acceleration: in [m/s^2], shape (3,).
    """

    sec: int
    nanosec: int
    orientation_xyzw: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray


#: Doubles of an Imu after its header: orientation 4, covariance 9, angular velocity 3,
#: covariance 9, linear acceleration 3, covariance 9.
_IMU_DOUBLES = 37


def read_imu(data: bytes) -> ImuSample:
    """The sample of one sensor_msgs/Imu message.

    Raises:
        MessageError: the bytes are not an Imu.
    """
    sec, nanosec, p = _header(data)
    p = _align(p, 8)
    end = p + 8 * _IMU_DOUBLES
    if end > len(data):
        raise MessageError(f"imu: {len(data)} bytes, the fields end at {end}")
    v = np.frombuffer(data, "<f8", _IMU_DOUBLES, p)
    return ImuSample(sec, nanosec, v[0:4].copy(), v[13:16].copy(), v[25:28].copy())
