"""Imu and Odometry bytes patched from a template decode, with rclpy, to the message built."""

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu

from controller_pkg.ros.typed_field_template import (
    IMU_FIELDS,
    ODOMETRY_FIELDS,
    TypedFieldTemplate,
)


def _set(msg, path, value):
    *parents, name = path.split(".")
    for part in parents:
        msg = getattr(msg, part)
    setattr(msg, name, float(value))


@pytest.mark.parametrize(("template", "fields"), [
    (Imu(), IMU_FIELDS), (Odometry(), ODOMETRY_FIELDS)])
def test_patched_bytes_are_the_message_rclpy_would_serialize(template, fields):
    template.header.frame_id = "gsensor"
    if isinstance(template, Odometry):
        template.child_frame_id = "PELVIS_S"
        template.pose.covariance[[0, 7, 35]] = (1e-4, 2e-4, 3e-4)
    else:
        template.orientation_covariance[[0, 4, 8]] = 1e-6
    serializer = TypedFieldTemplate(template, fields)
    rng = np.random.default_rng(2)
    for _ in range(20):
        values = rng.normal(size=len(fields))
        sec, nanosec = int(rng.integers(0, 2**31)), int(rng.integers(0, 10**9))
        expected = deserialize_message(serialize_message(template), type(template))
        for path, value in zip(fields, values, strict=True):
            _set(expected, path, value)
        expected.header.stamp.sec, expected.header.stamp.nanosec = sec, nanosec
        got = deserialize_message(serializer.serialize(sec, nanosec, values), type(template))
        assert got == expected
        assert got.header.frame_id == "gsensor"  # kept from the template
        for path, value in zip(fields, values, strict=True):
            obj = got
            for part in path.split("."):
                obj = getattr(obj, part)
            assert obj == value


def test_a_field_that_is_not_a_double_is_refused():
    with pytest.raises(ValueError, match="child_frame_id"):
        TypedFieldTemplate(Odometry(), ("child_frame_id",))
