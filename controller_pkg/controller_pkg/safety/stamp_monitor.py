"""The clock of the joint states: repeated, gone back (a restart), or jumped far ahead."""

import enum


class StampVerdict(enum.Enum):
    """What a joint state's stamp means for the controller."""

    NEW = "new"  # the next state: run a cycle
    REPEAT = "repeat"  # the last state again (a lockstep simulator re-publishing): same answer
    RESTART = "restart"  # the clock went back, or jumped and stayed: re-initialise on it
    REJECT = "reject"  # far ahead of the clock, alone so far: not adopted


class StampMonitor:
    """Classify joint-state stamps [ns] against the last accepted one.

    A stamp earlier than the last is a restart (a simulator reset or restart: its clock starts
    again). A stamp more than ``jump`` ahead of the last is rejected, unless ``run`` such states
    in a row follow each other regularly (each within ``jump`` of the previous): the clock
    then really jumped and that is a restart too. One stray stamp 1000 s ahead therefore
    cannot lock the controller out of every later, normal state.

    Args:
        jump: largest accepted step between two states in [ns], > 0.
        run: consecutive regular states that make a jump a new clock, >= 1.
    """

    def __init__(self, jump: int = 1_000_000_000, run: int = 20):
        if jump <= 0 or run < 1:
            raise ValueError(f"jump must be > 0 [ns] and run >= 1, got {jump}, {run}")
        self.jump, self.run = int(jump), int(run)
        self.last: int | None = None
        self._ahead: list[int] = []

    def reset(self) -> None:
        """Forget the clock: the next stamp is taken as it comes."""
        self.last = None
        self._ahead = []

    def classify(self, t_ns: int) -> StampVerdict:
        """The verdict on a state stamped ``t_ns``; NEW and RESTART make it the last stamp."""
        last = self.last
        if last is None:
            self.last = t_ns
            return StampVerdict.NEW
        if t_ns == last:
            return StampVerdict.REPEAT
        if t_ns < last:
            self.last, self._ahead = t_ns, []
            return StampVerdict.RESTART
        if t_ns - last <= self.jump:
            self.last, self._ahead = t_ns, []
            return StampVerdict.NEW
        ahead = self._ahead
        if ahead and 0 < t_ns - ahead[-1] <= self.jump:
            ahead.append(t_ns)
        else:
            ahead[:] = [t_ns]
        if len(ahead) < self.run:
            return StampVerdict.REJECT
        self.last, self._ahead = t_ns, []
        return StampVerdict.RESTART
