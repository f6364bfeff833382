"""Controller.step: the reference integration scheme, hold/resync, limits, closed loop."""

import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.config import build_controller
from controller_pkg.errors import EstimationError, InfeasibleQp
from controller_pkg.robot_model import RobotModel

DT = 0.005


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def standing_q(robot):
    q = robot.q_reference.copy()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    sole = data.oMf[robot.frame_id("L_ANKLE_P_S")] * pin.SE3(np.eye(3), np.array(
        [0.038, 0.0, -0.1077]))
    q[2] = -sole.translation[2]
    return q


def config(**extra):
    cfg = {
        "dt": DT,
        "tasks": {
            "posture": {"type": "posture", "kp": 10.0},
            "right_hand": {"type": "frame_position", "frame": "r_wrist", "kp": 50.0,
                           "weight": 100.0},
        },
        "constraints": {
            "left_shoulder": {"type": "joint_position", "joints": ["L_SHOULDER_R", "L_SHOULDER_P"],
                              "formulation": {"type": "adaptive_gains", "h_d": 0.1}},
        },
    }
    cfg.update(extra)
    return cfg


def imu(q, v):
    return q[3:7].copy(), v[3:6].copy()


def test_reference_is_carried_and_resynchronised_after_hold(robot):
    ctl = build_controller(config(), robot)
    q = standing_q(robot)
    v = np.zeros(robot.nv)
    r0 = ctl.step(0.0, q[7:], imu(q, v))
    assert r0.resynchronised
    vdot0 = r0.vdot[6:]
    np.testing.assert_allclose(r0.command.q, q[7:] + 0.5 * DT**2 * vdot0, atol=1e-12)
    np.testing.assert_allclose(r0.command.qd, vdot0 * DT, atol=1e-12)
    # the robot does not move (encoders unchanged): the command keeps integrating from itself
    r1 = ctl.step(DT, q[7:], imu(q, v))
    assert not r1.resynchronised
    q_star, qd_star = r0.command.q, r0.command.qd
    expected = q_star + qd_star * DT + 0.5 * DT**2 * r1.vdot[6:]
    np.testing.assert_allclose(r1.command.q, expected, atol=1e-12)
    np.testing.assert_allclose(r1.command.qd, qd_star + r1.vdot[6:] * DT, atol=1e-12)
    held = ctl.hold()
    assert held is r1.command
    r2 = ctl.step(2 * DT, q[7:], imu(q, v))
    assert r2.resynchronised
    np.testing.assert_allclose(r2.command.q, q[7:] + 0.5 * DT**2 * r2.vdot[6:], atol=1e-12)


def test_failed_step_raises_keeps_last_command_and_resyncs(robot):
    ctl = build_controller(config(), robot)
    q = standing_q(robot)
    v = np.zeros(robot.nv)
    r0 = ctl.step(0.0, q[7:], imu(q, v))
    ctl.step(DT, q[7:], imu(q, v))
    with pytest.raises(EstimationError):
        ctl.step(2 * DT, np.full(robot.n_joints, np.nan), imu(q, v))
    assert ctl.last_command is not None and ctl.last_command is not r0.command
    assert ctl.step(3 * DT, q[7:], imu(q, v)).resynchronised


def test_infeasible_step_raises_infeasible_qp_when_relaxation_is_off(robot):
    cfg = config(constraints={
        # a bound far above the knee with a stiff damper: the knee cannot get there in one step
        "knee": {"type": "joint_position", "joints": ["L_KNEE"], "q_min": [2.5], "q_max": [2.6],
                 "formulation": {"type": "velocity_damper", "h_d": 1.0, "alpha": 200.0}},
        "knee_r": {"type": "joint_position", "joints": ["R_KNEE"], "q_min": [0.0],
                   "q_max": [0.1], "formulation": {"type": "velocity_damper", "h_d": 1.0,
                                                   "alpha": 200.0}},
    }, qp={"max_iter": 50, "relax": False})
    ctl = build_controller(cfg, robot)
    q = standing_q(robot)
    v = np.zeros(robot.nv)
    with pytest.raises(InfeasibleQp) as err:
        ctl.step(0.0, q[7:], imu(q, v))
    assert err.value.problem.C.shape[0] == ctl.builder.layout.in_blocks[-1][2]


def test_command_respects_joint_limits(robot):
    cfg = config(constraints={}, joint_limits={"enabled": False})  # the guard alone
    cfg["tasks"]["posture"]["target"] = {"L_KNEE": 2.61}
    cfg["tasks"]["posture"]["kp"] = 1e4
    ctl = build_controller(cfg, robot)
    q = standing_q(robot)
    q[7 + robot.joint_index("L_KNEE")] = 2.6179
    v = np.zeros(robot.nv)
    for k in range(5):
        r = ctl.step(k * DT, q[7:], imu(q, v))
        assert np.all(r.command.q <= robot.limits.q_max)
        assert np.all(r.command.q >= robot.limits.q_min)


@pytest.mark.parametrize("rows", [True, False])
def test_the_qp_and_the_guard_agree_on_joint_limits(robot, rows):
    """A posture target 0.3 rad beyond a limit, the joints where the command puts them (a
    perfect servo): with the default joint-limit rows the QP stops the joint at its limit and
    the guard never clips; without them the QP plans through it and the guard clips, counted."""
    cfg = config(constraints={}, joint_limits={"enabled": rows})
    del cfg["tasks"]["right_hand"]  # (it would hold the hand where it is)
    cfg["tasks"]["posture"].update(kp=40.0, target={"R_SHOULDER_R": 0.175 + 0.3})
    ctl = build_controller(cfg, robot)
    model = robot.model
    q, v = standing_q(robot), np.zeros(robot.nv)
    j = robot.joint_index("R_SHOULDER_R")
    for k in range(300):
        r = ctl.step(k * DT, q[7:], imu(q, v))
        q_next = pin.integrate(model, q, v * DT + 0.5 * r.vdot * DT**2)
        v = v + r.vdot * DT
        q_next[7:], v[6:] = r.command.q, r.command.qd
        q = q_next
    clips = ctl.counters()["guard.position"]
    print(f"rows {rows}: R_SHOULDER_R {q[7 + j]:.5f} (limit {robot.limits.q_max[j]:.5f}), "
          f"guard position clips {clips}")
    assert q[7 + j] <= robot.limits.q_max[j] + 1e-9  # the guard holds it, with or without
    if rows:
        assert clips == 0
        assert q[7 + j] > robot.limits.q_max[j] - 0.01  # it still reaches its limit
    else:
        assert clips > 100  # every cycle at the limit is a clip, and counted


def test_constraint_states_and_times_are_reported(robot):
    ctl = build_controller(config(), robot)
    q = standing_q(robot)
    r = ctl.step(0.0, q[7:], imu(q, np.zeros(robot.nv)))
    # balance and joint_limits: defaults
    assert [c.name for c in r.constraints] == ["left_shoulder", "balance", "joint_limits"]
    c = r.constraints[0]
    assert c.name == "left_shoulder" and c.formulation == "adaptive_gains"
    assert c.geometry and c.kind == "position"
    assert c.h.shape == c.hd.shape == c.kp.shape == c.active.shape == (4,)
    np.testing.assert_allclose(c.h_d, 0.1)
    t = r.times
    assert 0 < t.estimate + t.kinematics + t.assembly + t.solve <= t.total
    assert r.command.names == robot.joint_names


def test_kinematic_closed_loop_reaches_hand_target_with_feet_fixed(robot):
    """The command's vdot integrated as the next state, 300 steps (1.5 s).

    The hand settles where the posture task and the default base orientation task (weight 1000:
    the base no longer leans toward the target) balance it: 10.9 mm short at 1 s, 9.2 at 1.5 s,
    9.0 at 2 s (7.8 at weight 100).
    """
    ctl = build_controller(config(), robot)
    model, data = robot.model, robot.model.createData()
    q = standing_q(robot)
    v = np.zeros(robot.nv)
    pin.framesForwardKinematics(model, data, q)
    hand = robot.frame_id("r_wrist")
    target = data.oMf[hand].translation + np.array([0.1, 0.0, 0.0])
    ctl.builder.tasks[1].set_target(target)
    feet = [c.sole_placement(type("K", (), {"data": data})) for c in ctl.builder.contacts]
    for k in range(300):
        r = ctl.step(k * DT, q[7:], imu(q, v))
        q_measured = q
        q = pin.integrate(model, q, v * DT + 0.5 * r.vdot * DT**2)
        v = v + r.vdot * DT
    pin.framesForwardKinematics(model, data, q)
    assert np.linalg.norm(data.oMf[hand].translation - target) < 0.01  # 10 cm -> < 1 cm
    for c, f0 in zip(ctl.builder.contacts, feet, strict=True):
        f1 = c.sole_placement(type("K", (), {"data": data}))
        assert np.linalg.norm(f1.translation - f0.translation) < 1e-4
        assert np.linalg.norm(pin.log3(f1.rotation @ f0.rotation.T)) < 1e-4
    # the estimator tracked the integrated base (feet fixed: the anchors hold)
    np.testing.assert_allclose(r.state.q[:3], q_measured[:3], atol=1e-4)
