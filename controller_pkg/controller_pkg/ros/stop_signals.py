"""SIGINT and SIGTERM as a request to stop spinning, answered between two callbacks.

rclpy's own handlers shut the context down from inside the signal, whatever is running: a
callback that is publishing at that moment fails with "publisher's context is invalid", which
the EventsExecutor logs as ``[FATAL] Exception in 'subscriptions' callback`` (and the
single-threaded executor raises). With :class:`StopSignals` installed after ``rclpy.init``, a
signal only sets a flag; the node's spin loop sees it, stops spinning, and ``main`` destroys the
node and shuts the context down when no callback runs. The node then exits with code 0.
"""

import signal

from rclpy.signals import uninstall_signal_handlers

#: The signals that ask a node to stop.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopSignals:
    """Replace rclpy's SIGINT/SIGTERM handlers by a flag (main thread only).

    Attributes:
        received: the first stop signal received, or None.
    """

    def __init__(self):
        self.received: signal.Signals | None = None
        uninstall_signal_handlers()
        for sig in STOP_SIGNALS:
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum, _frame) -> None:
        if self.received is None:
            self.received = signal.Signals(signum)

    def __bool__(self) -> bool:
        """True once a stop signal arrived."""
        return self.received is not None

    @property
    def name(self) -> str:
        """``SIGINT``/``SIGTERM``, or an empty string before any signal."""
        return self.received.name if self.received is not None else ""
