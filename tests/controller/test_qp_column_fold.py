"""Joint-bound rows folded into one two-sided row per joint (qp/column_fold.py) change nothing.

The folded QP has the row form's feasible set: same solution (within the solver's tolerance)
at states where joint bounds bind, the tighter of two constraints' bounds on one joint, and a
relaxed cycle still reports the joint-limit row that gave way, by name.
"""

import numpy as np
import pytest
from test_controller import DT, config, imu, standing_q

from controller_pkg.config import build_controller
from controller_pkg.constraints import JointPositionBounds, JointVelocityBounds
from controller_pkg.contacts import FootContact
from controller_pkg.formulations import AdaptiveGains
from controller_pkg.kinematics import make_kinematics, update_dynamics
from controller_pkg.qp import ConstraintPair, ProxQpSolver, QpBuilder
from controller_pkg.qp.qp_builder import FOLDED_BLOCK, QP_INFINITY
from controller_pkg.qp.relaxing_solver import RELAXED, RELAXED_ROW
from controller_pkg.robot_model import RobotModel
from controller_pkg.tasks import FramePositionTask, PostureTask


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def moving_state(robot, rng, speed=0.6):
    """A standing posture perturbed, its joints moving (towards their limits, for some)."""
    q = standing_q(robot)
    q[7:] += 0.1 * rng.standard_normal(robot.n_joints)
    q[7:] = np.clip(q[7:], robot.limits.q_min + 0.02, robot.limits.q_max - 0.02)
    v = np.zeros(robot.nv)
    v[6:] = speed * rng.standard_normal(robot.n_joints)
    kin = make_kinematics(robot, q, v)
    update_dynamics(robot, kin)
    return kin


def builder(robot, constraints):
    tasks = [PostureTask("posture", robot),
             FramePositionTask("hand", robot, "r_wrist", kp=50.0, weight=100.0)]
    contacts = [FootContact("left_foot", robot, "L_ANKLE_P_S"),
                FootContact("right_foot", robot, "R_ANKLE_P_S")]
    return QpBuilder(robot, tasks, contacts, constraints, DT)


def test_the_folded_qp_has_the_row_forms_solution_where_joint_bounds_bind(robot):
    """All joints' position bounds (wide margin: many rows enforced) and velocity bounds."""
    joints = list(robot.joint_names)
    b = builder(robot, [
        ConstraintPair(JointPositionBounds("limits", robot, joints), AdaptiveGains(0.5)),
        ConstraintPair(JointVelocityBounds("speed", robot, joints, scale=0.5),
                       AdaptiveGains(0.5))])
    assert b.layout.fold is not None and b.layout.rows(FOLDED_BLOCK).stop - \
        b.layout.rows(FOLDED_BLOCK).start == robot.n_joints  # 4 rows a joint -> 1
    rng = np.random.default_rng(11)
    folded, rows = (ProxQpSolver(eps_abs=1e-9, max_iter=200) for _ in range(2))
    binding = 0
    for k in range(12):
        kin = moving_state(robot, rng, speed=0.3)
        if k == 0:
            b.reset(kin)
        b.tasks[1].set_target(rng.uniform([0.1, -0.6, 0.6], [0.6, 0.2, 1.4]))
        p = b.build(kin, k * DT)
        r = p.row_form()
        assert r.C.shape[0] == p.C.shape[0] + 3 * robot.n_joints
        if k == 1:  # a copy (what InfeasibleQp carries) still unfolds after the next builds
            kept, kept_rows = p.copy(), (r.C.copy(), r.l.copy(), r.u.copy())
        x, xr = folded.solve(p).x, rows.solve(r).x
        nv = robot.nv
        np.testing.assert_allclose(x[:nv], xr[:nv], atol=1e-6)
        # every row of the row form holds at the folded QP's solution
        cx = r.C @ x
        assert np.all(cx >= r.l - 1e-7) and np.all(cx <= r.u + 1e-7)
        # and some joint bounds bind there (else the comparison says little)
        fs = p.layout.rows(FOLDED_BLOCK)
        at_bound = (np.abs(p.C[fs] @ x - p.l[fs]) < 1e-6) | (np.abs(p.C[fs] @ x - p.u[fs]) < 1e-6)
        binding += int(at_bound.sum())
    assert binding >= 12
    copied = kept.row_form()
    for got, want in zip((copied.C, copied.l, copied.u), kept_rows, strict=True):
        np.testing.assert_array_equal(got, want)
    # without the fold, the builder's layout is the row form's
    unfolded = QpBuilder(robot, b.tasks, b.contacts, b.constraints, DT, fold_columns=False)
    assert unfolded.layout == b.layout.row_layout and unfolded.layout.fold is None


@pytest.mark.parametrize("speed", [0.2, -0.2])
def test_two_constraints_on_one_joint_take_the_tighter_bounds(robot, speed):
    """The default joint limits and a user's window on one elbow: max of lowers, min of uppers.

    The elbow moves towards the window's upper bound (speed > 0) or its lower one; the
    window, inside the URDF's range, is the tighter bound there.
    """
    joints = ["R_SHOULDER_P", "R_ELBOW_P"]
    elbow = robot.joint_index("R_ELBOW_P")
    q = moving_state(robot, np.random.default_rng(3)).q
    qe = q[7 + elbow]
    near, far = (0.03, 0.3) if speed > 0 else (0.3, 0.03)  # the side it moves to is near
    window = JointPositionBounds("window", robot, ["R_ELBOW_P"], q_min=qe - far,
                                 q_max=qe + near)
    b = builder(robot, [
        ConstraintPair(JointPositionBounds("joint_limits", robot, joints), AdaptiveGains(3.0)),
        ConstraintPair(window, AdaptiveGains(0.1))])
    v = np.zeros(robot.nv)
    v[6 + elbow] = speed
    kin = make_kinematics(robot, q, v)
    update_dynamics(robot, kin)
    b.reset(kin)
    p = b.build(kin, 0.0)
    (_, lim), (_, win) = p.constraint_rows
    n = len(joints)
    # rows select: lower rows +vdot_j >= lower, upper rows -vdot_j >= lower
    lowers = np.array([lim.lower[1], win.lower[0]])
    uppers = -np.array([lim.lower[n + 1], win.lower[1]])
    side = uppers if speed > 0 else lowers
    assert lim.active[(n if speed > 0 else 0) + 1] and win.active[int(speed > 0)]
    assert np.all(np.abs(side) < QP_INFINITY) and side[0] != side[1]
    fs = p.layout.rows(FOLDED_BLOCK)
    row = fs.start + int(np.flatnonzero(p.C[fs, 6 + elbow])[0])
    assert p.l[row] == max(lowers) and p.u[row] == min(uppers)
    # the window is the tighter one: the elbow decelerates for it, not for the URDF's
    tight = uppers[1] if speed > 0 else lowers[1]
    assert tight == (min(uppers) if speed > 0 else max(lowers))
    x = ProxQpSolver(eps_abs=1e-9, max_iter=200).solve(p).x
    r = p.row_form()
    assert np.all(r.C @ x >= r.l - 1e-7)  # every row of both constraints holds
    assert min(lowers) - 1e-7 <= max(lowers) - 1e-7 <= x[6 + elbow] <= min(uppers) + 1e-7


def test_a_folded_constraint_with_a_joint_velocity_one_shares_the_row(robot):
    """From the config: the default joint limits and a user's joint_velocity on a joint."""
    cons = {"elbow_speed": {"type": "joint_velocity", "joints": ["R_ELBOW_P"], "scale": 0.5,
                            "formulation": {"type": "adaptive_gains", "h_d": 0.1}}}
    ctl = build_controller(config(constraints=cons), robot)
    lay = ctl.builder.layout
    fold = lay.fold
    names = [name for name, _, _ in lay.in_blocks]
    assert "joint_limits" not in names and "elbow_speed" not in names
    row_names = [name for name, _, _ in lay.row_layout.in_blocks]
    assert "joint_limits" in row_names and "elbow_speed" in row_names
    column = 6 + robot.joint_index("R_ELBOW_P")
    assert sum(fold.columns[t] == column for t in fold.targets) == 4  # 2 + 2 rows, one row
    q, v = standing_q(robot), np.zeros(robot.nv)
    res = ctl.step(0.0, q[7:], imu(q, v))
    assert {s.name for s in res.constraints} >= {"joint_limits", "elbow_speed"}


def test_a_relaxed_joint_limit_row_is_reported_by_name(robot):
    """The default joint limits' L_KNEE lower bound pushed 0.4 rad above the knee by a stiff
    damper: out of reach within the torque limits, that row is relaxed and named."""
    ctl = build_controller(config(qp={}, joint_limits={
        "formulation": {"type": "velocity_damper", "h_d": 1.0, "alpha": 200.0}}), robot)
    assert ctl.builder.layout.fold is not None
    limits = next(p.geometry for p in ctl.builder.constraints if p.name == "joint_limits")
    knee = limits.joints.index("L_KNEE")
    q, v = standing_q(robot), np.zeros(robot.nv)
    limits.bound.set(q[7 + robot.joint_index("L_KNEE")] + 0.4, 0.0, 0.0, knee)
    r = None
    for k in range(3):  # the first, cold cycle may spend its budget on the hard QP: held
        try:
            r = ctl.step(k * DT, q[7:], imu(q, v))
        except Exception:  # noqa: BLE001, S112 - a held cycle; the next one is relaxed
            continue
        if r.qp_status == RELAXED:
            break
    assert r is not None and r.qp_status == RELAXED
    assert "joint_limits/L_KNEE:lower" in r.relaxed_rows
    states = {s.name: s for s in r.constraints}
    relaxation = states["joint_limits"].relaxation
    assert relaxation.shape == (2 * len(limits.joints),)
    assert relaxation[knee] > 1.0
    others = np.delete(relaxation, knee)
    assert np.all(others <= RELAXED_ROW)
    # the relaxation is per row of the row form (the folded C has one row a joint)
    assert r.relaxation.size == ctl.builder.layout.row_layout.in_blocks[-1][2]
    assert r.relaxation.size > ctl.builder.layout.in_blocks[-1][2]
