r"""The write path of one recorded topic: serialized bytes and message info in, a bag message out.

.. math:: \text{publish\_time} = t_{source}, \qquad
    \text{log\_time} = \begin{cases} \text{header.stamp} & \text{use\_header\_stamp} \\
    \text{now}_{sim} & \text{use\_sim\_time} \\ t_{reception} & \text{otherwise} \end{cases}

where :math:`t_{source}` [ns] is the middleware's source (publish) timestamp of the message and
:math:`t_{reception}` [ns] its reception timestamp, both on the wall clock. It is called once per
message, so it does the least: no decoding, a few attribute look-ups, one ``BagWriter.write``.
"""

import inspect
import time
from collections.abc import Callable

from controller_pkg.recording.bag_writer import BagWriter
from controller_pkg.recording.message_definition import header_stamp_ns

_POSITIONAL = inspect.Parameter.POSITIONAL_ONLY


class TopicRecorder:
    """Callable subscription callback that writes each message of one topic to a bag.

    rclpy executors call it in two ways, and both are accepted: ``callback(data, info)``
    (``SingleThreadedExecutor``) and ``callback((data, info))`` (the ``EventsExecutor`` of rclpy
    7.1, which passes the pair as one argument to callbacks that want message info). Its
    signature says two arguments, so that rclpy asks for the message info at all.

    Args:
        writer: the bag writer.
        open_channel: returns the writer's channel id of the topic; called at the first
            message (the publishers' QoS offers are known by then) unless ``channel`` is given.
        channel: channel id when already registered.
        now_ns: the log-time clock [ns] (e.g. the node's sim clock); None = the reception
            timestamp of the message info.
        use_header_stamp: log time = ``header.stamp`` (types whose first field is a Header).
        on_write_error: called with the exception and the error count when a write fails.

    Attributes:
        received: messages delivered to the callback.
        written: messages written.
        write_errors: messages that could not be written.
        closed: once True, messages are counted but not written.
    """

    __signature__ = inspect.Signature([inspect.Parameter("data", _POSITIONAL),
                                       inspect.Parameter("info", _POSITIONAL)])
    __slots__ = ("channel", "closed", "now_ns", "on_write_error", "open_channel", "received",
                 "use_header_stamp", "write", "write_errors", "written")

    def __init__(self, writer: BagWriter, open_channel: Callable[[], int] | None = None,
                 channel: int | None = None, now_ns: Callable[[], int] | None = None,
                 use_header_stamp: bool = False,
                 on_write_error: Callable[[Exception, int], None] | None = None):
        if channel is None and open_channel is None:
            raise ValueError("TopicRecorder needs a channel or an open_channel callable")
        self.write = writer.write
        self.open_channel = open_channel
        self.channel = channel
        self.now_ns = now_ns
        self.use_header_stamp = use_header_stamp
        self.on_write_error = on_write_error
        self.received = 0
        self.written = 0
        self.write_errors = 0
        self.closed = False

    def __call__(self, data, info=None):
        """Write one message (see the class docstring for the two calling conventions)."""
        if info is None:
            data, info = data
        self.received += 1
        if self.closed:
            return
        source = info["source_timestamp"]
        if self.now_ns is not None:
            log_time = self.now_ns()
        else:
            log_time = info["received_timestamp"] or time.time_ns()
        if self.use_header_stamp:
            log_time = header_stamp_ns(data) or log_time
        try:
            if self.channel is None:
                self.channel = self.open_channel()
            self.write(self.channel, log_time, data, source or log_time)
            self.written += 1
        except Exception as exc:  # disk full, ...: count, report, keep running
            self.write_errors += 1
            if self.on_write_error is not None:
                self.on_write_error(exc, self.write_errors)
