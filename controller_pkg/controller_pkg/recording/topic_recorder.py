r"""The write path of one recorded topic: serialized bytes and message info in, a bag message out.

.. math:: \text{publish\_time} = t_{source}, \qquad
    \text{log\_time} = \begin{cases} \text{stamp\_of(data)} & \text{e.g. header.stamp} \\
    \text{clock}(t_{reception}) & \text{use\_sim\_time} \\ t_{reception} & \text{otherwise}
    \end{cases}

where :math:`t_{source}` [ns] is the middleware's source (publish) timestamp of the message,
:math:`t_{reception}` [ns] its reception timestamp, both on the wall clock, and
:math:`\text{clock}` the ``/clock`` time at a reception time (:class:`.ClockHistory`). It is
called once per message, so it does the least: no decoding, a few attribute look-ups, one
``BagWriter.write``.
"""

import inspect
import time
from collections.abc import Callable

from controller_pkg.recording.bag_writer import BagWriter
from controller_pkg.recording.errors import RecordingError

_POSITIONAL = inspect.Parameter.POSITIONAL_ONLY


class TopicRecorder:
    """Callable subscription callback that writes each message of one topic to a bag.

    rclpy executors call it in two ways, and both are accepted: ``callback(data, info)``
    (``SingleThreadedExecutor``) and ``callback((data, info))`` (the ``EventsExecutor`` of rclpy
    7.1, which passes the pair as one argument to callbacks that want message info; a plain
    two-argument function fails there with "SystemError: null argument to internal routine").
    Its ``__signature__`` says two arguments, so that rclpy asks for the message info at all.

    Args:
        writer: the bag writer.
        open_channel: returns the writer's channel id of the topic; called at the first
            message (the publishers' QoS offers are known by then) unless ``channel`` is given.
        channel: channel id when already registered.
        log_clock: maps the reception timestamp [ns] to the log time [ns] (e.g.
            :meth:`.ClockHistory.at` under sim time); None = the reception timestamp itself.
        stamp_of: log time read from the message itself, e.g. ``header_stamp_ns`` (header.stamp)
            or ``clock_ns`` (a /clock message's own time); None when it gives None.
        on_write_error: called with the exception and the error count when a write fails.

    Raises:
        RecordingError: neither ``channel`` nor ``open_channel`` is given.

    Attributes:
        received: messages delivered to the callback.
        written: messages written.
        write_errors: messages that could not be written.
        lost: messages missing between two received ones: gaps in the publication sequence
            numbers of the message info (a reliable keep-last publisher overwrote messages not
            yet acknowledged). Exact for a topic with one publisher; with several, the jumps
            between their sequences are counted too.
        closed: once True, messages are counted but not written.
    """

    __signature__ = inspect.Signature([inspect.Parameter("data", _POSITIONAL),
                                       inspect.Parameter("info", _POSITIONAL)])
    __slots__ = ("channel", "closed", "last_sequence", "log_clock", "lost", "on_write_error",
                 "open_channel", "received", "stamp_of", "write", "write_errors",
                 "written")

    def __init__(self, writer: BagWriter, open_channel: Callable[[], int] | None = None,
                 channel: int | None = None, log_clock: Callable[[int], int] | None = None,
                 stamp_of: Callable[[bytes], int | None] | None = None,
                 on_write_error: Callable[[Exception, int], None] | None = None):
        if channel is None and open_channel is None:
            raise RecordingError("TopicRecorder needs a channel or an open_channel callable")
        self.write = writer.write
        self.open_channel = open_channel
        self.channel = channel
        self.log_clock = log_clock
        self.stamp_of = stamp_of
        self.on_write_error = on_write_error
        self.received = 0
        self.written = 0
        self.write_errors = 0
        self.lost = 0
        self.last_sequence = 0
        self.closed = False

    def __call__(self, data, info=None):
        """Write one message (see the class docstring for the two calling conventions)."""
        if info is None:
            data, info = data
        self.received += 1
        sequence = info.get("publication_sequence_number") or 0
        if sequence > self.last_sequence:
            if self.last_sequence:
                self.lost += sequence - self.last_sequence - 1
            self.last_sequence = sequence
        if self.closed:
            return
        source = info["source_timestamp"]
        log_time = info["received_timestamp"] or time.time_ns()
        if self.log_clock is not None:
            log_time = self.log_clock(log_time)
        if self.stamp_of is not None:
            log_time = self.stamp_of(data) or log_time
        try:
            if self.channel is None:
                self.channel = self.open_channel()
            self.write(self.channel, log_time, data, source or log_time)
            self.written += 1
        except Exception as exc:  # disk full, ...: count, report, keep running
            self.write_errors += 1
            if self.on_write_error is not None:
                self.on_write_error(exc, self.write_errors)
