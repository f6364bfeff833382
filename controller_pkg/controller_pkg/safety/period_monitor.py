"""The period of the joint states, learnt from their stamps, against the controller's dt."""

import statistics
from collections import deque


class PeriodMonitor:
    """The states' period from their stamps: a mismatch with ``dt``, and gaps.

    A gap is states missing (the controller was stopped, or the states were lost). The period
    is the median of the last ``window`` intervals, so lost states, pauses and gaps do not
    count; a period off ``dt`` by more than ``tolerance`` (relative) is a mismatch: the gains,
    the integration of q* and the deadlines all assume dt.

    Args:
        dt: the controller's period in [s], > 0.
        window: intervals measured before a verdict, >= 1.
        tolerance: relative difference of the period from dt that is a mismatch, > 0.
        gap_periods: an interval longer than this many dt is a gap, > 1.
    """

    def __init__(self, dt: float, window: int = 40, tolerance: float = 0.05,
                 gap_periods: float = 10.0):
        if dt <= 0 or window < 1 or tolerance <= 0 or gap_periods <= 1:
            raise ValueError(f"need dt > 0, window >= 1, tolerance > 0, gap_periods > 1; got "
                             f"{dt}, {window}, {tolerance}, {gap_periods}")
        self.dt, self.tolerance, self.gap_periods = float(dt), float(tolerance), gap_periods
        self._intervals: deque[float] = deque(maxlen=int(window))
        self._last: int | None = None
        self._period: float | None = None
        self.gaps = 0
        self.mismatches = 0  # times the period went from matching dt to not

    @property
    def period(self) -> float | None:
        """The measured period in [s], or None before ``window`` intervals."""
        return self._period

    @property
    def mismatch(self) -> bool:
        """Whether the measured period differs from dt beyond the tolerance."""
        period = self.period
        return period is not None and abs(period - self.dt) > self.tolerance * self.dt

    def reset(self) -> None:
        """Forget the clock (it went back: a simulator reset or restart)."""
        self._intervals.clear()
        self._last = self._period = None

    def observe(self, t_ns: int) -> float:
        """Note a state stamped ``t_ns``; its interval from the last in [s] if a gap, else 0."""
        last, self._last = self._last, int(t_ns)
        if last is None or t_ns <= last:
            return 0.0
        was = self.mismatch
        interval = (t_ns - last) * 1e-9
        self._intervals.append(interval)
        if len(self._intervals) == self._intervals.maxlen:
            # statistics.median: about 4 us on 40 values, numpy's 30x that on a deque
            self._period = statistics.median(self._intervals)
        if self.mismatch and not was:
            self.mismatches += 1
        if interval > self.gap_periods * self.dt:
            self.gaps += 1
            return interval
        return 0.0
