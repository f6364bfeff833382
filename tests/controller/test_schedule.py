"""EventSchedule: stamped set-points are applied at the cycle of their stamp, in order."""

import pytest

from controller_pkg.schedule import EventSchedule

S = 1_000_000_000


def test_entries_come_due_at_their_stamp_in_time_then_arrival_order():
    sched, log = EventSchedule(), []
    sched.push(3 * S, 0, "c", lambda t: log.append(("c", t)))
    sched.push(2 * S, 0, "a", lambda t: log.append(("a", t)))
    sched.push(2 * S, 0, "b", lambda t: log.append(("b", t)))
    assert sched.due(2 * S - 1) == []
    for t, _, apply in sched.due(2 * S + 5_000_000):  # the first cycle at or after 2 s
        apply(t)
    assert log == [("a", 2.0), ("b", 2.0)]
    assert len(sched) == 1
    for t, _, apply in sched.due(3 * S):
        apply(t)
    assert log[-1] == ("c", 3.0)


def test_stamp_zero_applies_at_the_next_cycle_with_its_time():
    sched = EventSchedule()
    sched.push(0, 7 * S, "now", lambda t: None)
    (t, what, _), = sched.due(7 * S + 5_000_000)
    assert (t, what) == (7.005, "now")


def test_a_stamp_beyond_the_horizon_is_refused_naming_both_clocks():
    sched = EventSchedule(horizon=60.0)
    with pytest.raises(ValueError, match=r"1800000000\.000 s is .* ahead .*1\.000 s"):
        sched.push(1_800_000_000 * S, 1 * S, "target", lambda t: None)
    sched.push(61 * S, 1 * S, "within", lambda t: None)  # 60 s ahead exactly: accepted
    assert len(sched) == 1
    sched.clear()
    assert sched.due(10**6 * S) == []
