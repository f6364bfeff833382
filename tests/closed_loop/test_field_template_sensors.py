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


def test_fields_probed_together_sit_where_each_probed_alone_does():
    """The offsets found a type at a time (one probe series for all of its fields) equal those
    of each field probed alone, whatever order the fields are given in (ConstraintStateArray
    of 70 rows: 630 fields, 2.1 s one at a time)."""
    from constraint_msgs.msg import ConstraintState, ConstraintStateArray
    from controller_pkg.ros.constraint_states_serializer import ROW_FIELDS
    from controller_pkg.ros.typed_field_template import (
        _TYPES,
        _field_type,
        _locate,
        _locate_together,
        _parent,
        _serialization_key,
    )

    msg = ConstraintStateArray()
    msg.states = [ConstraintState(name=f"c/{'r' * (i % 7)}", geometry="distance",
                                  formulation="adaptive_gains") for i in range(70)]
    fields = [f"states.{i}.{f}" for i in range(70) for f in ROW_FIELDS][::-1]  # reversed
    for dtype in ("<f8", "bool"):
        paths = [p for p in fields if _TYPES[_field_type(*_parent(msg, p))] == dtype]
        paths.sort(key=lambda p: _serialization_key(msg, p))
        places = [_parent(msg, p) for p in paths]
        together = _locate_together(msg, places, dtype)
        alone = [_locate(msg, *place, dtype) for place in places]
        assert together == alone and len(set(alone)) == len(paths) and min(alone) > 0
    serializer = TypedFieldTemplate(msg, fields)
    values = np.arange(len(fields)) * 0.5
    got = deserialize_message(serializer.serialize(3, 4, values), ConstraintStateArray)
    for path, value in zip(fields, values, strict=True):
        parent, name = _parent(got, path)
        assert getattr(parent, name) == (bool(value) if name == "active" else value)
