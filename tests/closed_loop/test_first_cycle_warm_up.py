"""The node's start-up warm-up step leaves the controller as it found it."""

import numpy as np
import pytest

from controller_pkg.config import build_controller
from controller_pkg.robot_model import RobotModel
from controller_pkg.ros.first_cycle_warm_up import warm_up


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def config():
    # the CoM task has no target: it takes the state of its first reset as its target
    return {
        "dt": 0.005,
        "tasks": {"posture": {"type": "posture", "kp": 10.0},
                  "com": {"type": "com", "kp": 10.0, "weight": 100.0}},
        "constraints": {
            "left_shoulder": {"type": "joint_position",
                              "joints": ["L_SHOULDER_R", "L_SHOULDER_P"],
                              "formulation": {"type": "adaptive_gains", "h_d": 0.1}}},
    }


def states(robot, n=200):
    """Joint samples away from the reference posture (the warm-up's), with a tilted IMU."""
    rng = np.random.default_rng(3)
    q0 = robot.q_reference[7:]
    for k in range(n):
        q = q0 + 0.03 * np.sin(0.02 * k + np.arange(q0.size)) + 1e-4 * rng.standard_normal(
            q0.size)
        tilt = 0.01 * np.sin(0.01 * k)
        quat = np.array([0.0, np.sin(tilt / 2), 0.0, np.cos(tilt / 2)])
        yield 1.0 + 0.005 * k, q, (quat, np.array([0.0, 0.001, 0.0]))


def test_commands_after_the_warm_up_are_those_of_a_fresh_controller(robot, monkeypatch):
    monkeypatch.setenv("QP_REPRODUCIBLE", "1")
    warmed, fresh = build_controller(config(), robot), build_controller(config(), robot)
    built = []
    assert warm_up(warmed, [built.append]) == ("", {})
    assert len(built) == 1 and built[0].constraints  # the builders saw a step's result
    for t, q, imu in states(robot):
        a, b = warmed.step(t, q, imu), fresh.step(t, q, imu)
        np.testing.assert_array_equal(a.command.q, b.command.q)
        np.testing.assert_array_equal(a.command.qd, b.command.qd)


def test_a_failing_builder_is_reported_and_the_controller_still_starts_clean(robot):
    warmed, fresh = build_controller(config(), robot), build_controller(config(), robot)

    def broken(result):
        raise ValueError("no template for this layout")

    assert warm_up(warmed, [broken]).failed == "ValueError: no template for this layout"
    t, q, imu = next(states(robot))
    np.testing.assert_array_equal(warmed.step(t, q, imu).command.q,
                                  fresh.step(t, q, imu).command.q)


def test_what_the_warm_up_step_counts_is_reported(robot):
    """The counters count over restarts: a count made by the warm-up step is named."""
    warmed = build_controller(config(), robot)
    step = warmed.step

    def relaxing_step(*args):  # as a reference posture outside a user's bounds would
        result = step(*args)
        warmed.solver.relaxed_cycles += 1
        warmed.gate.outlier_count += 2
        return result

    warmed.step = relaxing_step
    assert warm_up(warmed, []).counted == {"relaxed_cycles": 1, "measurement_outliers": 2}
