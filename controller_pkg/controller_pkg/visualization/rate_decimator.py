"""Which cycles publish at a lower rate: on a grid of the stamps, so a run is reproducible."""


class RateDecimator:
    """Says which stamps are due at ``rate``: the first stamp at or after each grid time.

    The grid is ``k / rate`` in the stamps' own clock (sim time in lockstep), so the same run
    publishes at the same stamps whatever the wall clock did; a stamp earlier than the last
    one (a simulator reset) restarts the grid.

    Args:
        rate: publications per second in [Hz]; 0: never.
    """

    def __init__(self, rate: float):
        self.period_ns = round(1e9 / rate) if rate > 0 else 0
        self._next = None
        self._last = None

    def due(self, t_ns: int) -> bool:
        """Whether the cycle stamped ``t_ns`` [ns] publishes (then the next grid time is set)."""
        if not self.period_ns:
            return False
        if self._next is None or (self._last is not None and t_ns < self._last):
            self._next = t_ns
        self._last = t_ns
        if t_ns < self._next:
            return False
        self._next = (t_ns // self.period_ns + 1) * self.period_ns
        return True
