"""The raw readers of /joint_states and /imu agree with rclpy's deserialisation, refuse junk."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState

from controller_pkg.ros.conversions import MessageError
from controller_pkg.ros.sensor_cdr import JointStateReader, read_imu


def _random_joint_state(rng) -> JointState:
    m = JointState()
    m.header.stamp.sec = int(rng.integers(0, 2**31))
    m.header.stamp.nanosec = int(rng.integers(0, 10**9))
    m.header.frame_id = "f" * int(rng.integers(0, 9))
    n = int(rng.integers(0, 6))
    m.name = ["j" * int(rng.integers(0, 7)) + str(i) for i in range(n)]
    for field in ("position", "velocity", "effort"):  # empty, one per name, or any length
        setattr(m, field, rng.normal(size=int(rng.choice([0, n, rng.integers(0, 5)]))).tolist())
    return m


def test_joint_states_read_as_rclpy_reads_them():
    rng = np.random.default_rng(0)
    reader = JointStateReader()
    for _ in range(400):
        data = serialize_message(_random_joint_state(rng))
        ref, got = deserialize_message(data, JointState), reader.read(data)
        assert (got.sec, got.nanosec) == (ref.header.stamp.sec, ref.header.stamp.nanosec)
        assert got.stamp_ns == ref.header.stamp.sec * 10**9 + ref.header.stamp.nanosec
        assert got.name == tuple(ref.name)
        for field in ("position", "velocity", "effort"):
            assert np.array_equal(getattr(got, field), np.asarray(getattr(ref, field)))


def test_repeated_names_are_reused_and_new_names_decoded():
    reader = JointStateReader()
    m = JointState(name=["a", "b"], position=[1.0, 2.0])
    first = reader.read(serialize_message(m))
    m.position = [3.0, 4.0]
    again = reader.read(serialize_message(m))
    assert again.name is first.name and again.position.tolist() == [3.0, 4.0]
    m.name = ["a", "c"]
    assert reader.read(serialize_message(m)).name == ("a", "c")


def test_imu_read_as_rclpy_reads_it():
    rng = np.random.default_rng(1)
    for _ in range(100):
        m = Imu()
        m.header.frame_id = "g" * int(rng.integers(0, 12))
        m.header.stamp.sec, m.header.stamp.nanosec = 3, int(rng.integers(0, 10**9))
        v = rng.normal(size=10)
        m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = v[:4]
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = v[4:7]
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = v[7:]
        for field in ("orientation", "angular_velocity", "linear_acceleration"):
            setattr(m, f"{field}_covariance", rng.normal(size=9))
        got = read_imu(serialize_message(m))
        assert (got.sec, got.nanosec) == (3, m.header.stamp.nanosec)
        assert np.array_equal(got.orientation_xyzw, v[:4])
        assert np.array_equal(got.angular_velocity, v[4:7])
        assert np.array_equal(got.linear_acceleration, v[7:])


@pytest.mark.parametrize("kind", ["joint_states", "imu"])
def test_truncated_or_foreign_bytes_are_a_message_error(kind):
    if kind == "imu":
        data, read = serialize_message(Imu()), read_imu
    else:
        data = serialize_message(JointState(name=["a", "b"], position=[1.0, 2.0]))
        read = JointStateReader().read
    # the fields end 8 bytes before the buffer does (rclpy's serialisation leaves a tail)
    for cut in range(len(data) - 9):
        with pytest.raises(MessageError):
            read(data[:cut])
    with pytest.raises(MessageError):
        read(b"\x01\x00" + data[2:])  # big-endian CDR is not what rmw_fastrtps writes
    huge = bytearray(data)
    huge[12:16] = (10**6).to_bytes(4, "little")  # frame_id length past the end
    with pytest.raises(MessageError):
        read(bytes(huge))
