"""The pacer's absolute schedule: late periods catch up without drift, overruns and resyncs
are counted, pauses are excluded from the pacing ratio."""

import numpy as np
import pytest

from sim_bridge.pacing import Pacer

T = 0.005


def test_deadlines_stay_on_the_absolute_schedule_whatever_the_lateness():
    pacer = Pacer(T, resync_periods=10, tolerance=1e-3)
    pacer.start(100.0)
    rng = np.random.default_rng(0)
    for k in range(1000):
        assert pacer.deadline == pytest.approx(100.0 + (k + 1) * T, abs=1e-9)
        pacer.reach(pacer.deadline + rng.uniform(0.0, 0.0009))  # jitter under the tolerance
        pacer.complete()
    assert pacer.overruns == 0 and pacer.resyncs == 0
    assert pacer.ratio(100.0 + 1000 * T) == pytest.approx(1.0, abs=1e-9)


def test_a_late_period_is_an_overrun_and_the_next_ones_catch_up():
    pacer = Pacer(T, resync_periods=10, tolerance=1e-3)
    pacer.start(0.0)
    now = 4.5 * T  # woke 3.5 periods after the first deadline
    late = []
    while pacer.deadline <= now:  # what the driver does: every period due, at once
        late.append(pacer.reach(now))
        pacer.complete()
    assert len(late) == 4 and pacer.overruns == 4 and pacer.resyncs == 0
    assert pacer.deadline == pytest.approx(5 * T)  # no drift: back on the schedule
    assert max(late) == pytest.approx(pacer.worst_lateness)


def test_hopelessly_late_moves_the_schedule_once():
    pacer = Pacer(T, resync_periods=10, tolerance=1e-3)
    pacer.start(0.0)
    pacer.reach(T)
    pacer.complete()
    now = 2 * T + 10 * T + 1e-4  # just beyond 10 periods late
    pacer.reach(now)
    assert pacer.resyncs == 1 and pacer.overruns == 1
    assert pacer.deadline == pytest.approx(now)  # due now, not 10 periods ago
    pacer.complete()
    assert pacer.deadline == pytest.approx(now + T)
    pacer.reach(now + T)
    assert pacer.resyncs == 1 and pacer.overruns == 1
    # the time lost shows in the ratio: 2 periods done in 13 periods of wall time
    assert pacer.ratio(now + T) == pytest.approx(2 * T / (now + T))


def test_exactly_resync_periods_late_still_catches_up():
    pacer = Pacer(T, resync_periods=10, tolerance=1e-3)
    pacer.start(0.0)
    pacer.reach(T + 10 * T - 1e-6)
    assert pacer.resyncs == 0 and pacer.deadline == pytest.approx(T)


def test_pauses_shift_the_schedule_and_are_not_in_the_ratio():
    pacer = Pacer(T)
    pacer.start(0.0)
    for k in range(100):
        pacer.reach((k + 1) * T)
        pacer.complete()
    pacer.pause(0.5)
    assert pacer.paused
    pacer.resume(2.5)  # 2 s paused
    assert pacer.deadline == pytest.approx(2.5 + T)
    for k in range(100):
        pacer.reach(2.5 + (k + 1) * T)
        pacer.complete()
    assert pacer.overruns == 0 and pacer.resyncs == 0
    assert pacer.ratio(3.0) == pytest.approx(1.0)


def test_restart_period_after_a_reset_is_not_counted():
    pacer = Pacer(T)
    pacer.start(0.0)
    pacer.reach(T)
    pacer.complete()
    pacer.restart_period(7.0)
    assert pacer.deadline == pytest.approx(7.0 + T)
    assert pacer.overruns == 0 and pacer.resyncs == 0


@pytest.mark.parametrize(("period", "resync"), [(0.0, 10), (-1.0, 10), (T, 0)])
def test_bad_arguments_are_refused(period, resync):
    with pytest.raises(ValueError):
        Pacer(period, resync)
