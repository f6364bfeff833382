"""Patched ConstraintStateArray and ControllerStatus bytes decode to what rclpy would build."""

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message

from constraint_msgs.msg import ConstraintStateArray, ControllerStatus
from controller_pkg.controller import ConstraintState
from controller_pkg.ros.constraint_states_serializer import ConstraintStatesSerializer
from controller_pkg.ros.conversions import constraint_states
from controller_pkg.ros.typed_field_template import TypedFieldTemplate


def _states(rng, rows=(2, 1), names=("elbows", "knee")):
    out = []
    for name, m in zip(names, rows, strict=True):
        def r(m=m):
            return rng.normal(size=m)
        out.append(ConstraintState(
            name, "distance", "adaptive_gains", "position",
            tuple(f"{name}_row{i}" for i in range(m)), rng.random(m) > 0.5, r(), r(), r(), r(),
            r(), r(), r(), np.full(m, 0.04), np.abs(r())))
    return tuple(out)


def test_rows_decode_to_the_message_of_constraint_states():
    rng = np.random.default_rng(3)
    serializer = ConstraintStatesSerializer()
    for k in range(20):
        states = _states(rng)
        states[0].hd[1] = np.inf  # non-finite reads as NaN, as conversions._f does
        stamp = Time(sec=k, nanosec=5_000_000 * k)
        got = deserialize_message(serializer.serialize(stamp, states), ConstraintStateArray)
        expected = constraint_states(stamp, states)
        assert str(got) == str(expected)  # NaN != NaN: compare the printed messages
        assert np.isnan(got.states[1].hd)
        assert [s.active for s in got.states] == [bool(a) for s in states for a in s.active]


def test_a_new_row_layout_builds_a_new_template():
    rng = np.random.default_rng(4)
    serializer = ConstraintStatesSerializer()
    stamp = Time(sec=1, nanosec=2)
    serializer.serialize(stamp, _states(rng))
    states = _states(rng, rows=(3, 2, 1), names=("elbows", "knee", "com"))
    got = deserialize_message(serializer.serialize(stamp, states), ConstraintStateArray)
    assert str(got) == str(constraint_states(stamp, states))
    empty = deserialize_message(serializer.serialize(stamp, ()), ConstraintStateArray)
    assert empty.states == [] and empty.header.stamp == stamp


def test_status_counters_of_every_width_are_patched():
    fields = ("qp_status", "iterations", "total_time_us", "cycle_count", "mode",
              "relaxed_rows", "max_relaxation", "distance_fallbacks")
    template = ControllerStatus(qp_status_text="solved", relaxed_row_names=["a/0", "b/1"])
    serializer = TypedFieldTemplate(template, fields)
    values = (6, 123456, 987.25, 2**40 + 3, 4, 7, 0.125, 99)
    got = deserialize_message(serializer.serialize(3, 4, values), ControllerStatus)
    assert [getattr(got, f) for f in fields] == list(values)
    assert got.qp_status_text == "solved" and got.relaxed_row_names == ["a/0", "b/1"]
    assert (got.header.stamp.sec, got.header.stamp.nanosec) == (3, 4)


def test_a_string_field_is_refused():
    with pytest.raises(ValueError, match="qp_status_text"):
        TypedFieldTemplate(ControllerStatus(), ("qp_status_text",))


def test_fields_are_located_whatever_rclpy_leaves_in_the_padding(monkeypatch):
    """rclpy leaves padding bytes uninitialised: in a process whose heap has been used they
    differ between two serializations of one message (seen in the full suite: every template
    was refused). Here the padding after each row's ``active`` is random in every call."""
    from controller_pkg.ros import typed_field_template as tft

    rng = np.random.default_rng(5)
    msg = constraint_states(Time(sec=1, nanosec=2), _states(rng, rows=(3, 1), names=("a", "bb")))
    fields = [f"states.{i}.{f}" for i in range(4) for f in ("active", "h", "kv")]
    clean = TypedFieldTemplate(msg, fields)
    actives = [tft._locate(msg, msg.states[i], "active", "bool")
               for i in range(4)]
    padding = [o + 1 + k for o in actives for k in range((8 - (o + 1 - 4) % 8) % 8)]
    assert padding  # the layout has padding after the booleans
    real = tft.serialize_message

    def dirty(message):
        blob = bytearray(real(message))
        for o in padding:
            blob[o] = int(rng.integers(0, 256))
        return bytes(blob)

    monkeypatch.setattr(tft, "serialize_message", dirty)
    serializer = TypedFieldTemplate(msg, fields)
    values = rng.normal(size=len(fields))
    values[0::3] = [1, 0, 1, 1]
    got = deserialize_message(serializer.serialize(5, 6, values), ConstraintStateArray)
    assert [getattr(got.states[i], f) for i in range(4) for f in ("active", "h", "kv")] == \
        [bool(v) if k % 3 == 0 else v for k, v in enumerate(values)]
    assert clean.serialize(5, 6, values) != b""  # the clean template works too


def test_a_layout_without_template_publishes_rclpy_s_message(monkeypatch):
    from controller_pkg.ros import constraint_states_serializer as css

    def refuse(*_args):
        raise ValueError("not located")

    monkeypatch.setattr(css, "TypedFieldTemplate", refuse)
    serializer = ConstraintStatesSerializer()
    rng = np.random.default_rng(6)
    stamp = Time(sec=1, nanosec=2)
    for _ in range(3):
        states = _states(rng)
        assert str(serializer.serialize(stamp, states)) == str(constraint_states(stamp, states))
    assert serializer.unpatched == 1  # one layout, counted once
