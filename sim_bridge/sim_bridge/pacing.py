r"""Pacing against the wall clock on an absolute schedule.

Period k of a run started at wall time :math:`w_0` is due at

.. math:: d_k = w_0 + (k + 1)\,T

whatever happened before: a period reached late is done at once (catch-up), so lateness never
accumulates into drift. Reached more than ``tolerance`` after its deadline it counts as an
*overrun*; more than ``resync_periods`` periods late the schedule is hopeless and is moved
(:math:`w_0` shifted so that the period is due now): a *resync*, counted, after which the sim is
behind the wall clock by the time lost. Pauses shift the schedule too, but are neither counted
nor part of the wall time of the pacing ratio.

A ROS timer on the executor that publishes does not do this: it skips the ticks it was late for,
so long callbacks make the sim slip (0.86-0.97x measured).
"""

import math


class Pacer:
    """The deadlines of a periodic loop, with overrun and resync counting.

    Args:
        period: loop period in [s].
        resync_periods: lateness in periods beyond which the schedule is moved, >= 1.
        tolerance: lateness in [s] beyond which a period counts as an overrun.

    Attributes:
        overruns: periods reached more than ``tolerance`` after their deadline.
        resyncs: times the schedule was moved because it was hopelessly behind.
        periods: periods completed since :meth:`start`.
        worst_lateness: the largest lateness seen in [s].
    """

    def __init__(self, period: float, resync_periods: int = 40, tolerance: float = 1e-3):
        if not period > 0 or not math.isfinite(period):
            raise ValueError(f"period must be > 0, got {period}")
        if resync_periods < 1:
            raise ValueError(f"resync_periods must be >= 1, got {resync_periods}")
        self.period = float(period)
        self.resync_periods = int(resync_periods)
        self.tolerance = float(tolerance)
        self.overruns = 0
        self.resyncs = 0
        self.periods = 0
        self.worst_lateness = 0.0
        self._origin = 0.0
        self._index = 1
        self._started = None
        self._excluded = 0.0  # wall time paused
        self._paused_at = None

    def start(self, now: float) -> None:
        """Start the schedule: the first period is due one period after ``now``."""
        self._origin = now
        self._index = 1
        self._started = now
        self._excluded = 0.0
        self._paused_at = None
        self.periods = 0

    @property
    def started(self) -> bool:
        """Whether :meth:`start` was called."""
        return self._started is not None

    @property
    def deadline(self) -> float:
        """Wall time the pending period is due at in [s]."""
        return self._origin + self._index * self.period

    def reach(self, now: float) -> float:
        """Account for the pending period being started at ``now``; call once per period.

        Returns:
            The lateness in [s] (negative: early), before any resync.
        """
        late = now - self.deadline
        self.worst_lateness = max(self.worst_lateness, late)
        if late > self.tolerance:
            self.overruns += 1
        if late > self.resync_periods * self.period:
            self.resyncs += 1
            self._origin = now - self._index * self.period
        return late

    def complete(self) -> None:
        """The pending period is done: the next one is due one period after its deadline."""
        self._index += 1
        self.periods += 1

    def pause(self, now: float) -> None:
        """Stop the schedule (no deadline passes while paused)."""
        if self._paused_at is None:
            self._paused_at = now

    def resume(self, now: float) -> None:
        """Restart the schedule where it stopped, shifted by the time paused."""
        if self._paused_at is not None:
            shift = now - self._paused_at
            self._origin += shift
            self._excluded += shift
            self._paused_at = None

    @property
    def paused(self) -> bool:
        """Whether the schedule is paused."""
        return self._paused_at is not None

    def restart_period(self, now: float) -> None:
        """Make the pending period due one period after ``now`` (after a reset; not counted)."""
        self._origin = now - (self._index - 1) * self.period

    def ratio(self, now: float) -> float:
        """Sim time advanced over wall time elapsed since :meth:`start`, pauses excluded."""
        if self._started is None:
            return 0.0
        paused = self._excluded + (now - self._paused_at if self._paused_at is not None else 0)
        wall = now - self._started - paused
        return self.periods * self.period / wall if wall > 0 else 0.0
