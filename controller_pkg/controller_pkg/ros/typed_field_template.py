"""Messages serialized by patching numeric fields of any type, nested lists included.

rclpy's conversion of a message costs 20-250 us (an Imu with its covariance arrays, an Odometry,
a ConstraintStateArray, a ControllerStatus), every cycle, for a few values that change. rclpy
serializes a template once per layout (strings, list lengths); each message then costs a few
numpy stores of its stamp and values (published raw, ``Publisher.publish(bytes)``). Each field
is located by probing: the template is serialized with the field set to successive values, each
unlike the one before in every byte, and the one offset that holds each value in its
serialization is the field (padding, which rclpy leaves uninitialised, never does); the
template is then checked by a round trip through rclpy's deserializer.

The fields of one type are probed together: all set to the same probe value at once, the aligned
offsets that hold every probe in turn are those fields, in serialization order (six
serializations per type, not per field: a ConstraintStateArray of 70 rows took 2.1 s one field
at a time, which a node's first cycle paid). Only when that does not give one offset per field
(never seen) is each field probed alone.
"""

import struct
from collections.abc import Sequence

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

_ORIGIN = 4  # CDR alignment is relative to the end of the 4-byte encapsulation header
_STAMP = struct.Struct("<iI")

#: Bytes of the successive probe values: each differs from the one before in every byte.
_PROBE_BYTES = (0x11, 0x22, 0x33, 0x44, 0x55, 0x66)


def _probes(dtype: str) -> list:
    """Six probe values of a numpy dtype, each unlike the one before in every byte."""
    if dtype == "bool":
        return [False, True] * 3
    return [np.frombuffer(bytes([b]) * np.dtype(dtype).itemsize, dtype)[0].item()
            for b in _PROBE_BYTES]


#: rosidl type -> numpy dtype
_TYPES = {"double": "<f8", "boolean": "bool", "uint8": "u1", "octet": "u1", "uint32": "<u4",
          "uint64": "<u8"}


def _parent(msg, path: str):
    """The object holding the last part of a dotted path (digits index lists)."""
    *parents, name = path.split(".")
    for part in parents:
        msg = msg[int(part)] if part.isdigit() else getattr(msg, part)
    return msg, name


def _field_type(parent, name: str) -> str:
    return parent.get_fields_and_field_types()[name]


def _locate(msg, parent, name: str, dtype: str) -> int:
    """Byte offset of ``parent.name`` in ``msg``'s serialization; -1 if not exactly one.

    The field is set to six successive probe values, each unlike the one before in every byte;
    the offset is the one that holds each value in its serialization. rclpy leaves the padding
    uninitialised: in a process whose heap has been used, padding bytes differ from one
    serialization to the next, or repeat bytes of the one before (a plain difference between
    two serializations then looked several bytes wide, or two places); neither holds every
    probe in turn.
    """
    kept = getattr(parent, name)
    found = None
    for probe in _probes(dtype):
        setattr(parent, name, probe)
        pattern = np.frombuffer(np.array(probe, dtype).tobytes(), "u1")
        blob = np.frombuffer(serialize_message(msg), "u1")
        windows = np.lib.stride_tricks.sliding_window_view(blob, pattern.size)
        hits = np.all(windows == pattern, axis=1)
        found = hits if found is None else found & hits
    setattr(parent, name, kept)
    offsets = np.flatnonzero(found)
    return int(offsets[0]) if offsets.size == 1 else -1


def _serialization_key(msg, path: str) -> tuple[int, ...]:
    """Where a field comes in the serialization (CDR writes fields in definition order).

    Its place in each message's definition and each list's index along the path, depth first.
    """
    key, node = [], msg
    for part in path.split("."):
        if part.isdigit():
            key.append(int(part))
            node = node[int(part)]
        else:
            key.append(list(node.get_fields_and_field_types()).index(part))
            node = getattr(node, part)
    return tuple(key)


def _locate_together(msg, places: list[tuple[object, str]], dtype: str) -> list[int] | None:
    """Byte offsets of the fields ``places`` (parent, name), all of type ``dtype``.

    In the order of ``places``; None when the probes do not give exactly one offset per field.
    ``places`` must be in serialization order (:func:`_serialization_key`).
    """
    kept = [getattr(parent, name) for parent, name in places]
    size = np.dtype(dtype).itemsize
    found = None
    for probe in _probes(dtype):
        for parent, name in places:
            setattr(parent, name, probe)
        pattern = np.frombuffer(np.array(probe, dtype).tobytes(), "u1")
        blob = np.frombuffer(serialize_message(msg), "u1")
        windows = np.lib.stride_tricks.sliding_window_view(blob, size)[_ORIGIN::size]
        hits = np.all(windows == pattern, axis=1)
        found = hits if found is None else found & hits
    for (parent, name), value in zip(places, kept, strict=True):
        setattr(parent, name, value)
    offsets = _ORIGIN + size * np.flatnonzero(found)
    return [int(o) for o in offsets] if offsets.size == len(places) else None


class TypedFieldTemplate:
    """Serialize copies of ``template`` that differ in header.stamp and ``fields`` only.

    Args:
        template: a message with a ``header``; everything but the stamp and ``fields`` (strings,
            list lengths, other values) is kept as it is here.
        fields: dotted paths of numeric fields (``"states.0.h"``, ``"iterations"``), in the
            order of the values given to :meth:`serialize`; types double, boolean, uint8,
            uint32 and uint64.

    Raises:
        ValueError: a field of another type, or a layout that could not be located.
    """

    def __init__(self, template, fields: Sequence[str]):
        self.fields = tuple(fields)
        kind = type(template)
        msg = deserialize_message(serialize_message(template), kind)  # a copy
        by_type: dict[str, list[int]] = {}
        places = []
        for i, path in enumerate(self.fields):
            parent, name = _parent(msg, path)
            dtype = _TYPES.get(_field_type(parent, name))
            if dtype is None:
                raise ValueError(f"{kind.__name__}: {path} is not a numeric field")
            places.append((parent, name))
            by_type.setdefault(dtype, []).append(i)
        groups: dict[str, tuple[list[int], list[int]]] = {}
        for dtype, members in by_type.items():
            size = np.dtype(dtype).itemsize
            members.sort(key=lambda i: _serialization_key(msg, self.fields[i]))
            offsets = _locate_together(msg, [places[i] for i in members], dtype) or \
                [_locate(msg, *places[i], dtype) for i in members]
            for i, offset in zip(members, offsets, strict=True):
                if offset < _ORIGIN or (offset - _ORIGIN) % size:
                    raise ValueError(f"{kind.__name__}: {self.fields[i]} not located in "
                                     "rclpy's serialization")
            groups[dtype] = ([(o - _ORIGIN) // size for o in offsets], members)
        self._buffer = bytearray(serialize_message(template))
        self._stamp_offset = _ORIGIN + 0  # header.stamp opens every message with a header
        self._views = [(np.frombuffer(self._buffer, dtype, (len(self._buffer) - _ORIGIN)
                                      // np.dtype(dtype).itemsize, _ORIGIN),
                        np.array(index), np.array(order)) for dtype, (index, order)
                       in groups.items()]
        self._check(template)

    def _check(self, template) -> None:
        """Patched bytes decode to the template with distinct values in every field."""
        kind = type(template)
        values = np.arange(1, len(self.fields) + 1) % 2 ** 7  # fits every type, booleans aside
        check = deserialize_message(self.serialize(7, 8, values), kind)
        if (check.header.stamp.sec, check.header.stamp.nanosec) != (7, 8):
            raise ValueError(f"{kind.__name__}: header stamp not at the start")
        for path, value in zip(self.fields, values, strict=True):
            parent, name = _parent(check, path)
            got = getattr(parent, name)
            if got != (bool(value) if isinstance(got, bool) else value):
                raise ValueError(f"{kind.__name__}: {path} decodes to {got!r}, not {value}")

    def serialize(self, sec: int, nanosec: int, values) -> bytes:
        """CDR bytes of the message stamped (sec, nanosec) with ``values``, one per field.

        Values are cast to each field's type (booleans and counters from floats).
        """
        _STAMP.pack_into(self._buffer, self._stamp_offset, sec, nanosec)
        values = np.asarray(values, dtype=float)
        for view, index, order in self._views:
            view[index] = values[order]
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
