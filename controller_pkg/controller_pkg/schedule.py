"""Set-points and bound changes applied at the control cycle of their time stamp.

A target or bound command stamped ahead of the controller's clock waits here and is applied by
the first control cycle whose state is stamped at or after it. A scenario's timeline then acts
at the same state in every run, however late its messages travel (lockstep runs are
reproducible), and a user can schedule a set-point instead of racing the clock.
"""

import heapq
import itertools
from collections.abc import Callable
from dataclasses import dataclass, field

from controller_pkg.errors import ConfigurationError

#: Stamps farther ahead than this are refused by default [s]: most likely another clock.
DEFAULT_HORIZON = 3600.0


def seconds(t_ns: int) -> float:
    """A stamp [ns] in [s], as ROS stamps are read (sec + 1e-9 nanosec), bit for bit."""
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return sec + 1e-9 * nanosec


@dataclass(order=True)
class _Entry:
    t_ns: int
    seq: int
    what: str = field(compare=False)
    apply: Callable[[float], None] = field(compare=False)


class EventSchedule:
    """A time-ordered queue of actions keyed by the integer time stamp [ns] they are due at.

    Args:
        horizon: largest accepted lead of a stamp over the clock in [s], > 0.
    """

    def __init__(self, horizon: float = DEFAULT_HORIZON):
        if not horizon > 0:
            raise ConfigurationError("schedule.horizon", f"must be > 0 [s], got {horizon}")
        self.horizon_ns = int(horizon * 1e9)
        self._heap: list[_Entry] = []
        self._seq = itertools.count()

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, t_ns: int, now_ns: int, what: str, apply: Callable[[float], None]) -> None:
        """Queue ``apply(t)`` (t in [s]) for the first cycle stamped at or after ``t_ns``.

        Args:
            t_ns: due time [ns]; 0 means at once (the next cycle).
            now_ns: stamp of the last state the controller saw [ns] (the clock).
            what: a description for logs (e.g. "target for 'right_hand'").
            apply: the action; it is given the due time (or the cycle's time when 0) in [s].

        Raises:
            ValueError: ``t_ns`` is more than the horizon ahead of ``now_ns``: the text says
                both times, so a stamp from another clock (wall time against sim time) shows.
        """
        if t_ns - now_ns > self.horizon_ns:
            raise ValueError(
                f"{what}: stamp {t_ns * 1e-9:.3f} s is {(t_ns - now_ns) * 1e-9:.3f} s ahead of "
                f"the controller's clock ({now_ns * 1e-9:.3f} s), beyond the "
                f"{self.horizon_ns * 1e-9:g} s horizon: stamp 0 applies at once")
        heapq.heappush(self._heap, _Entry(max(int(t_ns), 0), next(self._seq), what, apply))

    def due(self, now_ns: int) -> list[tuple[float, str, Callable[[float], None]]]:
        """Pop the entries due at ``now_ns`` [ns], in time then arrival order.

        Returns:
            (apply time [s], description, action) of each; the apply time is the entry's due
            time, or ``now_ns`` for an entry stamped 0.
        """
        out = []
        while self._heap and self._heap[0].t_ns <= now_ns:
            e = heapq.heappop(self._heap)
            out.append((seconds(e.t_ns if e.t_ns > 0 else now_ns), e.what, e.apply))
        return out

    def clear(self) -> None:
        """Drop every pending entry (a clock that went back: they belong to the old run)."""
        self._heap.clear()
