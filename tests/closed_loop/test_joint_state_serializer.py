"""JointStateSerializer writes what rclpy's own serializer would (decoded by rclpy)."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from controller_pkg.robot_model import RobotModel
from controller_pkg.ros.joint_state_serializer import JointStateSerializer


@pytest.mark.parametrize("fields", [("position", "velocity", "effort"),
                                    ("position", "velocity"), ("position",)])
def test_bytes_decode_to_the_stamp_names_and_arrays_given(fields):
    names = RobotModel.jvrc1().joint_names
    ser = JointStateSerializer(names, fields, frame_id="world")
    rng = np.random.default_rng(1)
    for sec, nanosec in ((1, 5_000_000), (1234, 999_999_999), (0, 0)):
        arrays = [rng.normal(size=len(names)) for _ in fields]
        msg = deserialize_message(ser.serialize(sec, nanosec, *arrays), JointState)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (sec, nanosec)
        assert msg.header.frame_id == "world"
        assert tuple(msg.name) == tuple(names)
        for f in ("position", "velocity", "effort"):
            got = np.asarray(getattr(msg, f))
            if f in fields:
                np.testing.assert_array_equal(got, arrays[fields.index(f)])
            else:
                assert got.size == 0


def test_wrong_sizes_and_fields_are_refused():
    ser = JointStateSerializer(["a", "b"], ("position",))
    with pytest.raises(ValueError, match="expected 2 values"):
        ser.serialize(0, 0, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="ordered subset"):
        JointStateSerializer(["a"], ("velocity", "position"))
