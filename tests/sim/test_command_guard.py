"""The command guard: malformed commands, and commands far from the measured joints, rejected by
kind; the rest clamped to the URDF limits and rate-limited from the *applied* target, for full,
partial and reordered commands."""

import numpy as np
import pytest

from sim_bridge.command_guard import CommandGuard
from sim_bridge.errors import CommandRejected, SimulatorConfigurationError

NAMES = ("A", "B", "C", "D")
Q_MIN = np.array([-1.0, -2.0, 0.0, -3.0])
Q_MAX = np.array([1.0, 2.0, 2.5, 3.0])
V_MAX = np.array([5.0, 10.0, 3.0, 0.0])  # D: no velocity limit in the URDF
T = 0.01  # control period [s]: rate steps 0.05, 0.1, 0.03 rad, none
#: Distinct measured positions, so a leash taken around the wrong joint shows.
MEASURED = np.array([0.1, -0.5, 1.2, 2.0])


def _guard(tolerance=0.25):
    return CommandGuard(NAMES, Q_MIN, Q_MAX, V_MAX, T, tolerance)


def test_malformed_commands_are_rejected_by_kind():
    guard = _guard()
    cases = [
        ("no_names", "no joint names", lambda: guard.index([])),
        ("unknown_name", "unknown joint name 'E'", lambda: guard.index(["A", "E"])),
        ("repeated_name", "repeated joint names", lambda: guard.index(["A", "B", "A"])),
        ("length", "position has 3 values for 4 joints",
         lambda: guard.check(np.zeros(3), None, None, MEASURED, MEASURED)),
        ("length", "velocity has 1 values for 2 joints",
         lambda: guard.check(np.zeros(2), np.zeros(1), guard.index(["B", "C"]), MEASURED,
                             MEASURED)),
        ("non_finite", "non-finite position for joint 'C'",
         lambda: guard.check(np.array([0, 0, np.nan, 0]), None, None, MEASURED, MEASURED)),
        ("non_finite", "non-finite velocity for joint 'B'",
         lambda: guard.check(np.zeros(2), np.array([0, -np.inf]), guard.index(["D", "B"]),
                             MEASURED, MEASURED)),
    ]
    for kind, text, call in cases:
        with pytest.raises(CommandRejected, match=text) as info:
            call()
        assert info.value.kind == kind
    assert guard.rejected == {"no_names": 1, "unknown_name": 1, "repeated_name": 1, "length": 2,
                              "non_finite": 2, "far_from_measured": 0}
    assert guard.total_rejected() == 7 and guard.last_rejection.startswith("non-finite velocity")
    assert guard.clamped == {"position_limit": 0, "velocity_limit": 0, "rate_limit": 0}


def test_limits_clamp_only_the_offending_joints_and_count_once_per_command():
    guard = _guard(tolerance=0.0)  # no tolerance: the limits (and the rate) alone
    q = np.array([0.5, -2.7, 3.0, 1.0])  # B below, C above its range
    applied = np.array([0.5, -2.0, 2.5, -3.0])  # within a rate step of the limited q*
    qd = np.array([-1000.0, 1.0, 2.0, 1000.0])  # A beyond 5 rad/s; D has no limit
    out = guard.check(q, qd, None, MEASURED, applied)
    np.testing.assert_array_equal(out.position, [0.5, -2.0, 2.5, 1.0])
    np.testing.assert_array_equal(out.velocity, [-5.0, 1.0, 2.0, 1000.0])
    assert set(out.clamped) == {"position_limit", "velocity_limit"}
    assert guard.clamped == {"position_limit": 1, "velocity_limit": 1, "rate_limit": 0}
    assert "joint 'B' q* -2.7 -> -2 rad (position limit)" in out.detail
    assert "joint 'A' qd* -1000 -> -5 rad/s (velocity limit)" in out.detail
    assert guard.total_rejected() == 0
    clean = guard.check(MEASURED + 0.01, None, None, MEASURED, MEASURED)
    assert clean.clamped == () and clean.detail == ""
    np.testing.assert_array_equal(clean.velocity, 0.0)


def test_any_sequence_of_commands_moves_a_joint_at_most_v_max_per_period():
    rng = np.random.default_rng(3)
    guard = _guard(tolerance=0.0)
    applied = MEASURED.copy()
    for _ in range(200):  # periods, each with 1 to 4 commands (several publishers)
        start = applied.copy()
        for _ in range(rng.integers(1, 5)):
            out = guard.check(rng.uniform(Q_MIN, Q_MAX), None, None, MEASURED, start)
            applied = out.position
        step = np.abs(applied - start)
        assert np.all(step[:3] <= V_MAX[:3] * T * (1 + 1e-6)), step
    assert guard.clamped["rate_limit"] > 100 and guard.total_rejected() == 0


def test_the_rate_is_limited_from_the_applied_target_not_the_measured_position():
    guard = _guard()
    applied = MEASURED + np.array([0.1, 0.0, 0.0, 0.0])  # the servo lags its target by 0.1
    out = guard.check(MEASURED + 0.2, None, None, MEASURED, applied)
    assert out.clamped == ("rate_limit",)
    np.testing.assert_allclose(out.position[:3], [0.25, -0.4, 1.23], atol=1e-9)
    assert out.position[3] == pytest.approx(2.2)  # D has no velocity limit: no rate limit
    assert "joint 'C' q* 1.4 -> 1.23 rad (more than v_max T" in out.detail
    # the controller's own step of exactly v_max T is not clamped
    exact = guard.check(MEASURED + V_MAX * T, None, None, MEASURED, MEASURED)
    assert exact.clamped == ()


def test_a_command_far_from_the_measured_joints_is_rejected_not_ratcheted():
    guard = _guard(tolerance=0.25)
    applied = MEASURED.copy()
    for _ in range(10):  # another publisher: q* + 1000 rad, ten periods in a row
        with pytest.raises(CommandRejected, match=r"joint 'B' q\* 999\.5 rad is 2\.5 rad from") \
                as info:
            guard.check(MEASURED + 1000.0, None, None, MEASURED, applied)
        assert info.value.kind == "far_from_measured"
    assert guard.rejected["far_from_measured"] == 10
    # within the tolerance of where the joints are (inside their limits): taken, rate-limited
    near = MEASURED + np.array([0.2, -0.2, 0.2, 0.2])
    out = guard.check(near, None, None, MEASURED, applied)
    assert out.clamped == ("rate_limit",) and guard.total_rejected() == 10


def test_a_joint_pushed_out_of_range_may_be_commanded_back_to_its_limit():
    guard = _guard(tolerance=0.1)
    measured = np.array([1.3, 0.0, 0.5, 0.0])  # A pushed 0.3 rad past its upper limit
    applied = np.array([1.0, 0.0, 0.5, 0.0])
    out = guard.check(np.array([1.3, 0.0, 0.5, 0.0]), None, None, measured, applied)
    assert out.position[0] == 1.0 and out.clamped == ("position_limit",)


@pytest.mark.parametrize("names", [("C",), ("C", "A"), ("D", "C", "B", "A")],
                         ids=["subset", "subset-reordered", "all-reversed"])
def test_tolerance_and_rate_apply_to_partial_and_reordered_commands(names):
    guard = _guard(tolerance=0.25)
    index = guard.index(names)
    target = MEASURED[index].copy()
    far = names.index("C")
    target[far] += 0.8  # C: 0.8 rad from its measured position (inside its range)
    with pytest.raises(CommandRejected, match="joint 'C' q"):
        guard.check(target, None, index, MEASURED, MEASURED)
    target[far] -= 0.6  # 0.2 rad: within the tolerance, beyond C's rate step of 0.03
    out = guard.check(target, None, index, MEASURED, MEASURED)
    assert out.clamped == ("rate_limit",)
    expected = MEASURED[index].copy()
    expected[far] += 0.03  # the rate is C's own, from C's own applied target
    np.testing.assert_allclose(out.position, expected)
    assert "joint 'C' q* 1.4 -> 1.23 rad" in out.detail
    np.testing.assert_array_equal(out.index, index)


def test_velocity_limits_follow_the_names_of_a_reordered_command():
    guard = _guard(tolerance=0.0)
    index = guard.index(("C", "A"))
    out = guard.check(np.array([1.0, 0.0]), np.array([100.0, -100.0]), index, MEASURED,
                      MEASURED)
    np.testing.assert_array_equal(out.velocity, [3.0, -5.0])  # C's limit, then A's


def test_a_negative_tolerance_or_a_zero_period_is_refused():
    with pytest.raises(SimulatorConfigurationError, match="command.tolerance"):
        CommandGuard(NAMES, Q_MIN, Q_MAX, V_MAX, T, -0.1)
    with pytest.raises(SimulatorConfigurationError, match="period"):
        CommandGuard(NAMES, Q_MIN, Q_MAX, V_MAX, 0.0, 0.25)
