"""The clock of the joint states: repeated, old, gone back (a restart), or jumped far ahead."""

import enum


class StampVerdict(enum.Enum):
    """What a joint state's stamp means for the controller."""

    NEW = "new"  # the next state: run a cycle
    REPEAT = "repeat"  # the last state again (a lockstep simulator re-publishing): same answer
    RESTART = "restart"  # the clock went back, or jumped and stayed: re-initialise on it
    REJECT = "reject"  # far ahead of the clock, alone so far: not adopted
    STALE = "stale"  # a little behind the clock, alone so far (an old or reordered message)


class StampMonitor:
    """Classify joint-state stamps [ns] against the last accepted one.

    A stamp more than ``stale`` earlier than the last is a restart (a simulator reset or
    restart: its clock starts again), at once. A stamp less than ``stale`` behind is an old
    message (delivered late, reordered, or replayed): rejected, unless ``stale_run`` such
    states in a row follow each other regularly (a restart shortly after the start, whose new
    clock has not yet caught up with the old). A single old message therefore never
    re-initialises the controller (which would drop its scheduled inputs and re-anchor its
    estimate). A stamp more than ``jump`` ahead of the last is rejected, unless ``run`` such
    states in a row follow each other regularly (each within ``jump`` of the previous): the
    clock then really jumped and that is a restart too. One stray stamp 1000 s ahead therefore
    cannot lock the controller out of every later, normal state.

    Args:
        jump: largest accepted step between two states in [ns], > 0.
        run: consecutive regular states that make a jump a new clock, >= 1.
        stale: how far behind the last a stamp is an old message, not a restart [ns], >= 0.
        stale_run: consecutive regular states behind the last that make a restart, >= 1.
    """

    def __init__(self, jump: int = 1_000_000_000, run: int = 20, stale: int = 100_000_000,
                 stale_run: int = 3):
        if jump <= 0 or run < 1 or stale < 0 or stale_run < 1:
            raise ValueError(f"jump must be > 0 [ns], run >= 1, stale >= 0 [ns] and "
                             f"stale_run >= 1, got {jump}, {run}, {stale}, {stale_run}")
        self.jump, self.run = int(jump), int(run)
        self.stale, self.stale_run = int(stale), int(stale_run)
        self.last: int | None = None
        self._ahead: list[int] = []
        self._behind: list[int] = []

    def reset(self) -> None:
        """Forget the clock: the next stamp is taken as it comes."""
        self.last = None
        self._ahead, self._behind = [], []

    def classify(self, t_ns: int) -> StampVerdict:
        """The verdict on a state stamped ``t_ns``; NEW and RESTART make it the last stamp."""
        last = self.last
        if last is None:
            self.last = t_ns
            return StampVerdict.NEW
        if t_ns == last:
            return StampVerdict.REPEAT
        if t_ns < last:
            if last - t_ns <= self.stale and not self._regular(self._behind, t_ns,
                                                               self.stale_run):
                return StampVerdict.STALE
            self.last, self._ahead, self._behind = t_ns, [], []
            return StampVerdict.RESTART
        if t_ns - last <= self.jump:
            self.last, self._ahead, self._behind = t_ns, [], []
            return StampVerdict.NEW
        if not self._regular(self._ahead, t_ns, self.run):
            return StampVerdict.REJECT
        self.last, self._ahead, self._behind = t_ns, [], []
        return StampVerdict.RESTART

    def _regular(self, chain: list[int], t_ns: int, run: int) -> bool:
        """Add ``t_ns`` to a chain of regular stamps: True once it is ``run`` long.

        Regular: each within ``jump`` after the one before; else the chain starts again.
        """
        if chain and 0 < t_ns - chain[-1] <= self.jump:
            chain.append(t_ns)
        else:
            chain[:] = [t_ns]
        return len(chain) >= run
