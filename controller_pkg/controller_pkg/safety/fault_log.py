"""Counts of every rejection, hold, fallback and outlier, by kind, with a log throttle per kind."""

import time


class FaultLog:
    """Counts events by kind; says when one should be logged (at most once a period per kind).

    One kind flooding the log (a bad topic at 200 Hz) then never hides another kind.

    Args:
        period: least time between two log lines of one kind in [s], >= 0.
        clock: time source in [s] (monotonic by default).
    """

    def __init__(self, period: float = 1.0, clock=time.monotonic):
        self.period = float(period)
        self.clock = clock
        self.counts: dict[str, int] = {}
        self.last_text: dict[str, str] = {}
        self._logged: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def record(self, kind: str, text: str = "") -> str | None:
        """Count one event of ``kind``; the line to log now, or None (throttled).

        The line says how many events of the kind were not logged since the last line.
        """
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if text:
            self.last_text[kind] = text
        now = self.clock()
        last = self._logged.get(kind)
        if last is not None and now - last < self.period:
            self._suppressed[kind] = self._suppressed.get(kind, 0) + 1
            return None
        self._logged[kind] = now
        hidden = self._suppressed.pop(kind, 0)
        return text + (f" ({hidden} more '{kind}' events since the last report)" if hidden
                       else "")

    def total(self, *kinds: str) -> int:
        """Sum of the counts of ``kinds`` (all kinds when none is given)."""
        return sum(v for k, v in self.counts.items() if not kinds or k in kinds)
