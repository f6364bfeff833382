"""FaultLog: every event counted by kind, one log throttle per kind (a flood of one kind never
hides another), the hidden events reported with the next line of their kind."""

from controller_pkg.safety.fault_log import FaultLog


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_one_throttle_per_kind():
    clock = Clock()
    log = FaultLog(1.0, clock)
    assert log.record("target", "bad target") == "bad target"
    for _ in range(50):  # a flood of one kind at 200 Hz
        clock.t += 0.005
        assert log.record("target", "bad target") is None
    assert log.record("imu", "bad imu") == "bad imu"  # another kind still gets through
    clock.t = 1.0
    line = log.record("target", "bad target")
    assert line == "bad target (50 more 'target' events since the last report)"
    assert log.counts == {"target": 52, "imu": 1} and log.total("imu") == 1
    assert log.total() == 53 and log.last_text["imu"] == "bad imu"


def test_zero_period_logs_everything():
    log = FaultLog(0.0, Clock())
    assert all(log.record("guard", "clamped") == "clamped" for _ in range(3))
