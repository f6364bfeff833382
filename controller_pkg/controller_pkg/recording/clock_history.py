r"""The simulated time at a message's reception, from the ``/clock`` messages received before it.

.. math:: t_{log}(m) = \text{clock}(c^*), \qquad
    c^* = \arg\max_{c:\ t_{rec}(c) \le t_{rec}(m)} t_{rec}(c)

with :math:`t_{rec}` [ns] the middleware's reception timestamps (wall clock). Reading the node's
ROS clock when the callback runs gives the time at processing instead: its TimeSource keeps one
``/clock`` message (depth 1), so every message of a batch taken at once got the batch's last
``/clock`` (up to 0.23 s of sim time late in a lockstep run).
"""

import bisect
import inspect
import struct

_POSITIONAL = inspect.Parameter.POSITIONAL_ONLY
_LE = struct.Struct("<iI")
_BE = struct.Struct(">iI")


def clock_ns(data: bytes) -> int:
    """The time [ns] of a serialized ``rosgraph_msgs/msg/Clock`` (CDR, either byte order)."""
    sec, nanosec = (_LE if data[1] & 1 else _BE).unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


class ClockHistory:
    """``/clock`` values by reception time; a raw ``/clock`` subscription callback.

    Called as ``history(data, info)`` or ``history((data, info))`` (see
    :class:`~controller_pkg.recording.TopicRecorder`).

    Args:
        capacity: entries kept [messages]; the older half is dropped when full.
    """

    __signature__ = inspect.Signature([inspect.Parameter("data", _POSITIONAL),
                                       inspect.Parameter("info", _POSITIONAL)])

    def __init__(self, capacity: int = 8192):
        self.capacity = capacity
        self._received: list[int] = []
        self._clock: list[int] = []

    def __call__(self, data, info=None):
        """Add one raw ``/clock`` message with its message info."""
        if info is None:
            data, info = data
        self.add(info["received_timestamp"], clock_ns(data))

    def add(self, received_ns: int, clock: int):
        """Add the value ``clock`` [ns] received at ``received_ns`` [ns] (any order)."""
        if not self._received or received_ns >= self._received[-1]:
            self._received.append(received_ns)
            self._clock.append(clock)
        else:
            i = bisect.bisect_right(self._received, received_ns)
            self._received.insert(i, received_ns)
            self._clock.insert(i, clock)
        if len(self._received) > self.capacity:
            half = len(self._received) // 2
            del self._received[:half], self._clock[:half]

    def at(self, received_ns: int) -> int:
        """The clock [ns] last received at or before ``received_ns`` [ns]; 0 before any."""
        received = self._received
        if received and received_ns >= received[-1]:
            return self._clock[-1]
        i = bisect.bisect_right(received, received_ns)
        return self._clock[i - 1] if i else 0
