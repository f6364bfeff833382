"""The always-solvable fallback: lexicographic relaxation of an infeasible QP, by priority."""

import dataclasses

import numpy as np
import pytest
from test_controller import DT, config, imu, standing_q

from controller_pkg.config import build_controller
from controller_pkg.errors import ConfigurationError, InfeasibleQp, SolveBudgetExhausted
from controller_pkg.qp import ProxQpSolver, QpLayout, QpProblem
from controller_pkg.qp.lexicographic_relaxation import LexicographicRelaxation
from controller_pkg.qp.relaxing_solver import RELAXED, RelaxingSolver
from controller_pkg.qp.solve_budget import SolveBudget
from controller_pkg.robot_model import RobotModel

INF = 1e20


def toy(rows, priorities, n=2):
    """A QP in x (n,) of cost |x|^2 / 2 with rows (c, l, u) at the given priorities."""
    C = np.array([c for c, _, _ in rows], dtype=float)
    l = np.array([lo for _, lo, _ in rows], dtype=float)
    u = np.array([up for _, _, up in rows], dtype=float)
    blocks = tuple((f"r{i}", i, i + 1) for i in range(len(rows)))
    layout = QpLayout(n, 0, 0, False, (), blocks, tuple(priorities))
    return QpProblem(np.eye(n), np.zeros(n), np.zeros((0, n)), np.zeros(0), C, l, u,
                     np.zeros((0, n)), np.zeros(0), layout)


def relax(problem):
    out = LexicographicRelaxation(ProxQpSolver).solve(problem)
    assert not isinstance(out, str), out
    return out


def test_a_higher_priority_row_holds_and_the_lower_one_takes_the_whole_violation():
    # x0 >= 1 (priority 1) against x0 <= -1 (priority 2)
    out = relax(toy([([1, 0], 1.0, INF), ([1, 0], -INF, -1.0)], [1, 2]))
    assert out.x[0] == pytest.approx(1.0, abs=1e-4)
    assert out.relaxation[0] == pytest.approx(0.0, abs=1e-4)
    assert out.relaxation[1] == pytest.approx(2.0, abs=1e-4)
    assert out.levels == (1, 2)


def test_rows_of_one_priority_share_the_violation_in_least_squares():
    out = relax(toy([([1, 0], 1.0, INF), ([1, 0], -INF, -1.0)], [1, 1]))
    assert out.x[0] == pytest.approx(0.0, abs=1e-4)
    np.testing.assert_allclose(out.relaxation, [1.0, 1.0], atol=1e-4)


def test_priority_zero_rows_are_never_relaxed():
    # x0 <= 0.5 is a friction-like row (priority 0); x0 >= 1 gives way by 0.5
    out = relax(toy([([1, 0], -INF, 0.5), ([1, 0], 1.0, INF), ([0, 1], 3.0, INF)], [0, 1, 2]))
    assert out.x[0] <= 0.5 + 1e-6
    # relaxed by 0.5 and at most RELATIVE_ROW_TOLERANCE (1e-3) of that more
    assert out.x[0] == pytest.approx(0.5, abs=1e-3)
    np.testing.assert_allclose(out.relaxation, [0.0, 0.5, 0.0], atol=1e-3)
    assert out.x[1] == pytest.approx(3.0, abs=1e-4)  # the feasible lower level still holds


def test_torque_limits_give_way_first_only_when_they_cannot_hold_with_the_contacts():
    # a friction-like row x0 >= 1 and a torque row x0 <= 0.5 (both never relaxed) cannot
    # hold together: the torque row is relaxed, before the user row x1 >= 2
    p = toy([([1, 0], 1.0, INF), ([1, 0], -INF, 0.5), ([0, 1], 2.0, INF)], [0, 0, 1])
    lay = p.layout
    p = dataclasses.replace(p, layout=dataclasses.replace(
        lay, in_blocks=(("friction", 0, 1), ("torque", 1, 2), ("user", 2, 3))))
    relaxation = LexicographicRelaxation(ProxQpSolver)
    out = relaxation.solve(p)
    assert not isinstance(out, str), out
    assert out.x[0] == pytest.approx(1.0, abs=1e-3)
    np.testing.assert_allclose(out.relaxation, [0.0, 0.5, 0.0], atol=1e-3)
    assert relaxation.torque_relaxations == 1
    # without a torque block to give way, the cycle fails
    bare = toy([([1, 0], 1.0, INF), ([1, 0], -INF, 0.5), ([0, 1], 2.0, INF)], [0, 0, 1])
    assert isinstance(LexicographicRelaxation(ProxQpSolver).solve(bare), str)


def test_a_violation_is_measured_in_the_rows_units():
    # 10 x0 >= 10 against 10 x0 <= -10: x0 = 1, the second row is violated by 20 (not by 2)
    out = relax(toy([([10, 0], 10.0, INF), ([10, 0], -INF, -10.0)], [1, 2]))
    assert out.relaxation[1] == pytest.approx(20.0, rel=1e-4)


def test_a_feasible_problem_keeps_its_hard_solution():
    p = toy([([1, 1], 1.0, INF), ([1, -1], -INF, 0.2), ([0, 1], -2.0, 2.0)], [1, 2, 3])
    hard = ProxQpSolver().solve(p).x
    out = relax(p)
    np.testing.assert_allclose(out.x, hard, atol=1e-6)
    assert np.all(out.relaxation < 1e-6)


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


KNEES = {
    # the left knee pushed to [2.5, 2.6] rad and the right one to [0, 0.1] by stiff dampers:
    # neither can get there in one step within the torque limits
    "knee": {"type": "joint_position", "joints": ["L_KNEE"], "q_min": [2.5], "q_max": [2.6],
             "formulation": {"type": "velocity_damper", "h_d": 1.0, "alpha": 200.0}},
    "knee_r": {"type": "joint_position", "joints": ["R_KNEE"], "q_min": [0.0],
               "q_max": [0.1], "formulation": {"type": "velocity_damper", "h_d": 1.0,
                                               "alpha": 200.0}},
}


def test_an_infeasible_cycle_is_relaxed_and_reported(robot):
    ctl = build_controller(config(constraints=KNEES, qp={}), robot)
    q, v = standing_q(robot), np.zeros(robot.nv)
    # cold and infeasible, the first cycle's hard QP may spend most of the solve budget, and
    # what is left does not initialise the relaxation: held, counted
    with pytest.raises(SolveBudgetExhausted, match="time budget exhausted"):
        ctl.step(0.0, q[7:], imu(q, v))
    assert ctl.solver.budget_exhausted == 1
    r = ctl.step(DT, q[7:], imu(q, v))
    assert r.qp_status == RELAXED
    assert set(r.relaxed_rows) == {"knee/L_KNEE:lower", "knee_r/R_KNEE:upper"}
    states = {s.name: s for s in r.constraints}
    assert states["knee"].relaxation[0] > 1.0 and states["knee"].relaxation[1] == 0.0
    assert states["knee_r"].relaxation[1] > 1.0
    assert states["knee"].relaxation[1] == 0.0 and states["knee_r"].relaxation[0] == 0.0
    # what is never relaxed holds: torque limits, joint limits of the command
    assert np.all(np.abs(r.command.tau) <= robot.limits.tau_max * (1 + 1e-6))
    assert np.all(r.command.q <= robot.limits.q_max) and np.all(r.command.q >= robot.limits.q_min)
    assert ctl.solver.relaxed_cycles == 1 and ctl.solver.hard_failures == 1
    # the next cycle goes to the relaxation at once (a failing hard attempt costs its cap)
    r = ctl.step(2 * DT, q[7:], imu(q, v))
    assert r.qp_status == RELAXED and ctl.solver.hard_failures == 1


def test_the_hard_qp_is_tried_again_once_nothing_was_relaxed_for_a_while(robot):
    ctl = build_controller(config(constraints={}, qp={"settle_cycles": 3}), robot)
    solver = ctl.solver
    solver._relaxing = 3  # as after a relaxed cycle
    q, v = standing_q(robot), np.zeros(robot.nv)
    statuses = [ctl.step(k * DT, q[7:], imu(q, v)).qp_status for k in range(5)]
    assert statuses[:3] == ["solved (by the relaxation: nothing relaxed)"] * 3
    assert "PROXQP_SOLVED" in statuses[3] and "PROXQP_SOLVED" in statuses[4]


def test_the_hard_qp_is_tried_again_every_settle_cycles_while_relaxing(robot):
    # a cascade on a feasible problem reports slacks of its task weight times the rows'
    # multipliers: waiting for a cycle with nothing relaxed kept com_polygon_moving_004
    # relaxed for 655 cycles after one hard attempt out of its iterations
    ctl = build_controller(config(constraints=KNEES, qp={"settle_cycles": 3}), robot)
    q, v = standing_q(robot), np.zeros(robot.nv)
    with pytest.raises(SolveBudgetExhausted):  # cold (as above)
        ctl.step(0.0, q[7:], imu(q, v))
    failures = []
    for k in range(1, 10):
        assert ctl.step(k * DT, q[7:], imu(q, v)).qp_status == RELAXED
        failures.append(ctl.solver.hard_failures)
    assert failures == [1, 1, 1, 2, 2, 2, 2, 3, 3]  # 3 cycles skipped, then a retry


def test_relaxation_off_fails_the_cycle(robot):
    ctl = build_controller(config(constraints=KNEES, qp={"relax": False}), robot)
    q, v = standing_q(robot), np.zeros(robot.nv)
    with pytest.raises(InfeasibleQp):
        ctl.step(0.0, q[7:], imu(q, v))


def test_a_spent_time_budget_fails_the_cycle_and_is_counted(robot):
    ctl = build_controller(config(constraints=KNEES), robot)
    solver = ctl.solver
    assert isinstance(solver, RelaxingSolver)
    solver.budget = SolveBudget(1e-9, wall_clock=False)
    q, v = standing_q(robot), np.zeros(robot.nv)
    with pytest.raises(SolveBudgetExhausted, match="time budget exhausted"):
        ctl.step(0.0, q[7:], imu(q, v))
    assert solver.budget_exhausted >= 1


@pytest.mark.parametrize("priority", [0, -1, 1.5, "high", True])
def test_a_bad_priority_is_refused_with_its_name(robot, priority):
    cons = {"elbow": {"type": "joint_position", "joints": ["R_ELBOW_P"], "priority": priority,
                      "formulation": {"type": "adaptive_gains", "h_d": 0.1}}}
    with pytest.raises(ConfigurationError, match=r"constraints\.elbow\.priority"):
        build_controller(config(constraints=cons), robot)


def test_priorities_default_by_geometry_and_follow_the_params(robot):
    cons = {"elbow": {"type": "joint_position", "joints": ["R_ELBOW_P"],
                      "formulation": {"type": "adaptive_gains", "h_d": 0.1}},
            "box": {"type": "cartesian_box", "frame": "r_wrist", "lower": [-1, -1, 0],
                    "upper": [1, 1, 2], "formulation": {"type": "adaptive_gains", "h_d": 0.05}},
            "box_first": {"type": "cartesian_box", "frame": "l_wrist", "lower": [-1, -1, 0],
                          "upper": [1, 1, 2], "priority": 1,
                          "formulation": {"type": "adaptive_gains", "h_d": 0.05}},
            "com": {"type": "com_polygon", "vertices": [[0, -0.05], [0.1, -0.05], [0.1, 0.05],
                                                        [0, 0.05]],
                    "formulation": {"type": "adaptive_gains", "h_d": 0.03}}}
    ctl = build_controller(config(constraints=cons), robot)
    lay = ctl.builder.layout.row_layout  # per constraint (the joint bounds are folded in C)
    levels = dict(zip((b[0] for b in lay.in_blocks), lay.in_priorities, strict=True))
    assert levels["elbow"] == 1 and levels["box"] == 4 and levels["box_first"] == 1
    # balance (the feet) above a user's CoM polygon, both above the arms' constraints
    assert levels.get("balance", 2) == 2 and levels["com"] == 3
    assert levels["torque"] == 0 and levels["left_foot.friction"] == 0
