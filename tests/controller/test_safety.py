"""Safety stages alone: the command guard's invariants and the encoder gate's decisions."""

import numpy as np
import pytest

from controller_pkg.errors import ConfigurationError
from controller_pkg.robot_model import RobotModel
from controller_pkg.safety import CommandGuard, JointMeasurementGate

ROBOT = RobotModel.jvrc1()
LIM = ROBOT.limits
DT = 0.005


def test_guard_output_obeys_limits_velocity_and_step_whatever_the_input():
    guard = CommandGuard(LIM.q_min, LIM.q_max, LIM.v_max, DT, leash=0.2)
    rng = np.random.default_rng(0)
    q_meas = ROBOT.q_reference[7:].copy()
    prev = q_meas.copy()
    guard.reset(prev)
    kinds = set()
    for k in range(400):
        scale = [1e-3, 0.1, 5.0, 1e6][k % 4]
        q = q_meas + scale * rng.normal(size=q_meas.size)
        qd = scale * 100 * rng.normal(size=q_meas.size)
        if k % 7 == 0:
            q[rng.integers(q.size)] = np.nan
        if k % 11 == 0:
            qd[rng.integers(q.size)] = np.inf
        out = guard.apply(q, qd, q_meas)
        kinds.update(out.activated)
        assert np.all(np.isfinite(out.q)) and np.all(np.isfinite(out.qd))
        assert np.all(out.q >= LIM.q_min) and np.all(out.q <= LIM.q_max)
        assert np.all(np.abs(out.qd) <= LIM.v_max + 1e-12)
        assert np.all(np.abs(out.q - prev) <= LIM.v_max * DT + 1e-12)
        prev = out.q
        q_meas = np.clip(q_meas + 0.01 * rng.normal(size=q_meas.size), LIM.q_min, LIM.q_max)
    assert kinds == {"non_finite", "velocity", "leash", "step", "position"}
    assert all(guard.counts[k] > 0 for k in kinds)



@pytest.mark.filterwarnings("ignore:overflow encountered in reduce:RuntimeWarning")  # on purpose
def test_guard_counts_non_finite_samples_only():
    """NaN or Inf in q* or qd* holds the previous command; finite values whose sum overflows
    are clamped but not taken as non-finite."""
    guard = CommandGuard(LIM.q_min, LIM.q_max, LIM.v_max, DT)
    q0 = ROBOT.q_reference[7:].copy()
    guard.reset(q0)
    huge = np.full(q0.size, 1e308)
    assert "non_finite" not in guard.apply(q0, huge, q0).activated
    for bad in (np.nan, np.inf, -np.inf):
        guard.reset(q0)
        q = q0.copy()
        q[3] = bad
        out = guard.apply(q, np.zeros(q0.size), q0)
        assert "non_finite" in out.activated and out.q[3] == q0[3] and out.qd[3] == 0.0
    assert guard.counts["non_finite"] == 3

def test_guard_ramps_back_onto_the_leash_one_step_per_cycle():
    guard = CommandGuard(LIM.q_min, LIM.q_max, LIM.v_max, DT, leash=0.1)
    q_meas = ROBOT.q_reference[7:].copy()
    far = q_meas.copy()
    j = ROBOT.joint_index("R_SHOULDER_P")
    far[j] += 0.6  # a reference that ran away from the joint
    guard.reset(far)
    q = far
    steps = 0
    while abs(q[j] - q_meas[j]) > 0.1 + 1e-12:
        out = guard.apply(q, np.zeros_like(q), q_meas)
        assert far[j] - out.q[j] == pytest.approx(min(0.5, (steps + 1) * LIM.v_max[j] * DT))
        q, steps = out.q, steps + 1
    assert steps == int(np.ceil(0.5 / (LIM.v_max[j] * DT)))


def test_guard_refuses_missing_velocity_limits():
    with pytest.raises(ConfigurationError, match="velocity limit"):
        CommandGuard(LIM.q_min, LIM.q_max, np.zeros_like(LIM.v_max), DT)


def smooth(t):
    """A joint trajectory with up to 0.5 rad amplitude and 200 rad/s^2 of acceleration."""
    w = 20.0
    return 0.5 * np.sin(w * t) * np.ones(3), -0.5 * w * w * np.sin(w * t) * np.ones(3)


@pytest.mark.parametrize("spike", [0.02, 0.05, 0.3, 1.0])
def test_gate_replaces_an_encoder_spike_by_its_prediction(spike):
    gate = JointMeasurementGate(np.full(3, 10.0))
    errors = []
    for k in range(200):
        t = k * DT
        q, qdd = smooth(t)
        sample = q.copy()
        if k == 100:
            sample[1] += spike
        out = gate.check(t, sample, qdd)
        assert out.outliers[1] == (k == 100)
        assert not out.outliers[[0, 2]].any()
        errors.append(np.abs(out.q - q).max())
    assert max(errors) < 1e-3
    assert gate.outlier_count == 1 and gate.fault_count == 0


def test_gate_accepts_smooth_motion_and_declares_a_persistent_jump_a_fault():
    gate = JointMeasurementGate(np.full(3, 10.0), max_consecutive=5)
    for k in range(100):
        q, qdd = smooth(k * DT)
        assert not gate.check(k * DT, q, qdd).outliers.any()
    faults = []
    for k in range(100, 120):
        q, qdd = smooth(k * DT)
        q[0] += 0.4  # the joint really moved (a reset): not a spike
        out = gate.check(k * DT, q, qdd)
        faults.append(bool(out.fault[0]))
        if out.fault[0]:
            np.testing.assert_array_equal(out.q, q)  # taken as measured from then on
    assert faults.index(True) == 4 and sum(faults) == 1
    assert gate.fault_count == 1


def test_stamp_monitor_repeats_restarts_and_rejects_stray_future_stamps():
    from controller_pkg.safety.stamp_monitor import StampMonitor
    from controller_pkg.safety.stamp_monitor import StampVerdict as V

    ms = 1_000_000
    mon = StampMonitor(jump=1000 * ms, run=3)
    assert [mon.classify(t * 5 * ms) for t in (200, 201, 201)] == [V.NEW, V.NEW, V.REPEAT]
    assert mon.classify(10**6 * ms) == V.REJECT  # one stray state 1000 s ahead
    assert mon.classify(202 * 5 * ms) == V.NEW  # ... does not lock out the normal ones
    assert mon.classify(100 * 5 * ms) == V.RESTART  # the clock went back
    assert mon.classify(101 * 5 * ms) == V.NEW
    # an old message (reordered, delivered late) is rejected, the clock goes on
    assert [mon.classify(t * 5 * ms) for t in (102, 103, 101, 104)] == [
        V.NEW, V.NEW, V.STALE, V.NEW]
    # back by less than `stale` (a restart just after the start): three regular states make it
    assert [mon.classify(t * 5 * ms) for t in (95, 96, 97, 98)] == [
        V.STALE, V.STALE, V.RESTART, V.NEW]
    far = [10**6 * ms + k * 5 * ms for k in range(3)]
    assert [mon.classify(t) for t in far] == [V.REJECT, V.REJECT, V.RESTART]
    assert mon.last == far[-1]


def test_gate_after_a_fault_tests_the_joint_by_speed_then_by_prediction_again():
    """Just after a fault the joint's velocity is unknown (speed test only), one sample later
    it is known again; the gate keeps its own copy of the samples."""
    gate = JointMeasurementGate(np.full(3, 10.0), max_consecutive=2)
    for k in range(50):
        q, qdd = smooth(k * DT)
        gate.check(k * DT, q, qdd)
    offset = np.array([0.04, 0.0, 0.0])  # within the speed limit, off the prediction
    for k in (50, 51):
        q, qdd = smooth(k * DT)
        out = gate.check(k * DT, q + offset, qdd)
    assert out.fault[0] and gate.fault_count == 1
    # a further 0.03 rad: passes the speed test (0.075 rad a period), unknown velocity
    q, qdd = smooth(52 * DT)
    sample = q + offset + [0.03, 0.0, 0.0]
    out = gate.check(52 * DT, sample, qdd)
    assert not out.outliers.any()
    sample[:] = 0.0  # the caller reuses its buffer: the gate's history is its own
    # the velocity is known again (0.03 rad a period): stopping dead is 0.03 rad off it
    q, qdd = smooth(53 * DT)
    out = gate.check(53 * DT, q + offset + [0.03, 0.0, 0.0], qdd)
    assert out.outliers[0] and not out.outliers[1:].any()


def test_gate_holds_a_joint_without_velocity_where_it_was():
    """The second sample has no velocity to predict from: a jump beyond the speed limit is
    replaced by the first sample."""
    gate = JointMeasurementGate(np.full(3, 10.0))
    gate.check(0.0, np.zeros(3))
    out = gate.check(DT, np.array([0.0, 0.5, 0.0]), np.zeros(3))
    assert out.outliers.tolist() == [False, True, False]
    np.testing.assert_array_equal(out.q, np.zeros(3))
