"""PeriodMonitor: the states' period learnt from their stamps, mismatches with dt, gaps."""

import pytest

from controller_pkg.safety.period_monitor import PeriodMonitor

MS = 1_000_000


def feed(monitor, period_ms, n, start_ms=0.0):
    gaps = [monitor.observe(round((start_ms + k * period_ms) * MS)) for k in range(n)]
    return start_ms + (n - 1) * period_ms, gaps


@pytest.mark.parametrize(("period_ms", "mismatch"), [(5.0, False), (5.2, False), (10.0, True),
                                                     (4.0, True)])
def test_the_period_is_learnt_then_judged_against_dt(period_ms, mismatch):
    m = PeriodMonitor(0.005, window=40)
    feed(m, period_ms, 40)
    assert m.period is None and not m.mismatch  # 39 intervals: no verdict yet
    feed(m, period_ms, 2, 39 * period_ms)
    assert m.period == pytest.approx(period_ms * 1e-3)
    assert m.mismatch is mismatch and m.mismatches == int(mismatch)


def test_lost_states_and_a_pause_do_not_make_a_mismatch_but_a_gap_is_reported():
    m = PeriodMonitor(0.005, window=40)
    t, _ = feed(m, 5.0, 30)
    t, _ = feed(m, 10.0, 3, t)  # two states lost
    t, gaps = feed(m, 5.0, 30, t + 500.0)  # 0.5 s without states: a gap, then regular again
    assert gaps[0] == pytest.approx(0.5) and not any(gaps[1:])
    assert m.gaps == 1 and not m.mismatch and m.period == pytest.approx(0.005)


def test_reset_forgets_the_clock():
    m = PeriodMonitor(0.005, window=5)
    feed(m, 10.0, 6)
    assert m.mismatch
    m.reset()
    assert m.period is None and m.observe(0) == 0.0
