"""The command guard: malformed commands rejected by kind, the rest clamped to the URDF limits
and to a leash around the *measured* joint position, for full, partial and reordered commands."""

import numpy as np
import pytest

from sim_bridge.command_guard import CommandGuard
from sim_bridge.errors import CommandRejected

NAMES = ("A", "B", "C", "D")
Q_MIN = np.array([-1.0, -2.0, 0.0, -3.0])
Q_MAX = np.array([1.0, 2.0, 2.5, 3.0])
V_MAX = np.array([5.0, 10.0, 3.0, 0.0])  # D: no velocity limit in the URDF
#: Distinct measured positions, so a leash taken around the wrong joint shows.
MEASURED = np.array([0.1, -0.5, 1.2, 2.0])


def _guard(max_step=0.1):
    return CommandGuard(NAMES, Q_MIN, Q_MAX, V_MAX, max_step)


def test_malformed_commands_are_rejected_by_kind():
    guard = _guard()
    cases = [
        ("no_names", "no joint names", lambda: guard.index([])),
        ("unknown_name", "unknown joint name 'E'", lambda: guard.index(["A", "E"])),
        ("repeated_name", "repeated joint names", lambda: guard.index(["A", "B", "A"])),
        ("length", "position has 3 values for 4 joints",
         lambda: guard.check(np.zeros(3), None, None, MEASURED)),
        ("length", "velocity has 1 values for 2 joints",
         lambda: guard.check(np.zeros(2), np.zeros(1), guard.index(["B", "C"]), MEASURED)),
        ("non_finite", "non-finite position for joint 'C'",
         lambda: guard.check(np.array([0, 0, np.nan, 0]), None, None, MEASURED)),
        ("non_finite", "non-finite velocity for joint 'B'",
         lambda: guard.check(np.zeros(2), np.array([0, -np.inf]), guard.index(["D", "B"]),
                             MEASURED)),
    ]
    for kind, text, call in cases:
        with pytest.raises(CommandRejected, match=text) as info:
            call()
        assert info.value.kind == kind
    assert guard.rejected == {"no_names": 1, "unknown_name": 1, "repeated_name": 1, "length": 2,
                              "non_finite": 2}
    assert guard.total_rejected() == 7 and guard.last_rejection.startswith("non-finite velocity")
    assert guard.clamped == {"position_limit": 0, "velocity_limit": 0, "step": 0}


def test_limits_clamp_only_the_offending_joints_and_count_once_per_command():
    guard = _guard(max_step=0.0)  # no leash: the limits alone
    q = np.array([0.5, -2.7, 3.0, 1.0])  # B below, C above its range
    qd = np.array([-1000.0, 1.0, 2.0, 1000.0])  # A beyond 5 rad/s; D has no limit
    out = guard.check(q, qd, None, MEASURED)
    np.testing.assert_array_equal(out.position, [0.5, -2.0, 2.5, 1.0])
    np.testing.assert_array_equal(out.velocity, [-5.0, 1.0, 2.0, 1000.0])
    assert set(out.clamped) == {"position_limit", "velocity_limit"}
    assert guard.clamped == {"position_limit": 1, "velocity_limit": 1, "step": 0}
    assert "joint 'B' q* -2.7 -> -2 rad (position limit)" in out.detail
    assert "joint 'A' qd* -1000 -> -5 rad/s (velocity limit)" in out.detail
    assert guard.total_rejected() == 0
    clean = guard.check(np.array([0.0, 0.0, 1.0, 0.0]), None, None, MEASURED)
    assert clean.clamped == () and clean.detail == ""
    np.testing.assert_array_equal(clean.velocity, 0.0)


def test_step_is_measured_from_the_joint_not_from_the_last_command():
    guard = _guard(max_step=0.1)
    first = guard.check(MEASURED + 0.05, None, None, MEASURED)
    assert first.clamped == ()
    # The joints moved 0.3 rad (pushed, or the reference drifted): a command 0.35 rad from the
    # last accepted one but 0.05 from the joints is a small step, taken as is ...
    moved = MEASURED + 0.3
    moved[2] = 2.0  # keep C inside its range
    follow = guard.check(moved + 0.05, None, None, moved)
    assert follow.clamped == ()
    np.testing.assert_array_equal(follow.position, moved + 0.05)
    # ... and one back where the joints were is clamped to 0.1 rad from them, not refused.
    back = guard.check(MEASURED, None, None, moved)
    assert back.clamped == ("step",)
    np.testing.assert_allclose(back.position, moved - 0.1)
    assert guard.clamped["step"] == 1 and guard.total_rejected() == 0


def test_the_position_limit_wins_over_the_leash_when_a_joint_is_out_of_range():
    guard = _guard(max_step=0.1)
    measured = np.array([1.3, 0.0, 0.0, 0.0])  # A pushed 0.3 rad past its upper limit
    out = guard.check(np.array([1.3, 0.0, 0.0, 0.0]), None, None, measured)
    assert out.position[0] == 1.0 and "position_limit" in out.clamped


@pytest.mark.parametrize("names", [("C",), ("C", "A"), ("D", "C", "B", "A")],
                         ids=["subset", "subset-reordered", "all-reversed"])
def test_step_clamp_applies_to_partial_and_reordered_commands(names):
    guard = _guard(max_step=0.1)
    index = guard.index(names)
    target = MEASURED[index].copy()
    far = names.index("C")
    target[far] += 0.8  # C: 0.8 rad from its measured position (inside its range)
    out = guard.check(target, None, index, MEASURED)
    assert out.clamped == ("step",)
    expected = MEASURED[index].copy()
    expected[far] += 0.1  # the leash is around C's own measured position
    np.testing.assert_allclose(out.position, expected)
    assert "joint 'C' q* 2 -> 1.3 rad" in out.detail
    np.testing.assert_array_equal(out.index, index)


def test_velocity_limits_follow_the_names_of_a_reordered_command():
    guard = _guard(max_step=0.0)
    index = guard.index(("C", "A"))
    out = guard.check(np.array([1.0, 0.0]), np.array([100.0, -100.0]), index, MEASURED)
    np.testing.assert_array_equal(out.velocity, [3.0, -5.0])  # C's limit, then A's


def test_a_negative_step_is_refused():
    with pytest.raises(ValueError, match="max_step"):
        CommandGuard(NAMES, Q_MIN, Q_MAX, V_MAX, -0.1)
