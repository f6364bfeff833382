"""The robot's deceleration figures per row, against independent computations (Pinocchio RNEA)."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.config import build_contacts, build_controller
from controller_pkg.constraints import ComPolygon, JointPositionBounds
from controller_pkg.constraints.acceleration_capacity import (
    VELOCITY_REVERSAL_PERIODS,
    ZMP_ROOM_SHARE,
    AccelerationCapacity,
)
from controller_pkg.kinematics import make_kinematics, update_dynamics
from controller_pkg.robot_model import RobotModel

DT = 0.005


@pytest.fixture(scope="module")
def standing():
    robot = RobotModel.jvrc1()
    contacts = build_contacts(robot, {})
    kin = update_dynamics(robot, make_kinematics(robot, robot.q_reference.copy(),
                                                 np.zeros(robot.nv)))
    capacity = AccelerationCapacity(robot, contacts, robot.limits.tau_max, DT)
    capacity.reset(kin)
    capacity.update(kin)
    return robot, kin, capacity


def zmp_of(robot, q, vdot, ground_z):
    """ZMP on the ground of the contact wrench that RNEA needs for (q, v = 0, vdot)."""
    data = robot.model.createData()
    tau = pin.rnea(robot.model, data, q, np.zeros(robot.nv), vdot)
    wrench = data.oMi[1].act(pin.Force(tau[:6]))  # base wrench, in the world at its origin
    F, M = wrench.linear, wrench.angular
    return np.array([(ground_z * F[0] - M[1]) / F[2], (M[0] + ground_z * F[1]) / F[2]])


@pytest.mark.parametrize("angle", np.deg2rad([0.0, 90.0, 180.0, 270.0, 30.0, 225.0]))
def test_com_figure_puts_the_rnea_zmp_on_the_support_edge(standing, angle):
    """Accelerating the CoM at the full figure (no share) along a row's normal, with no
    vertical acceleration and no change of angular momentum, needs a contact wrench whose ZMP
    (from RNEA, independent of the pendulum formula) is on the support polygon's furthest
    corner along -n."""
    robot, kin, capacity = standing
    n = np.array([np.cos(angle), np.sin(angle)])
    a = capacity.com_rows(n[None])[0] / ZMP_ROOM_SHARE
    assert 0.3 < a < 3.0  # JVRC-1 half-sitting: a few tenths of g times room over height
    data = robot.model.createData()
    Ag = pin.computeCentroidalMap(robot.model, data, kin.q)
    mass = pin.computeTotalMass(robot.model)
    hdot = np.concatenate([mass * a * np.append(n, 0.0), np.zeros(3)])
    vdot = np.linalg.lstsq(Ag, hdot, rcond=None)[0]  # CoM and angular momentum exact
    ground = float(capacity.corners[:, 2].mean())
    p = zmp_of(robot, kin.q, vdot, ground)
    edge = (capacity.corners[:, :2] @ n).min()
    assert n @ p == pytest.approx(edge, abs=1e-6)
    # the CoM decelerates the row h = n^T c - b at a: d/dt^2 (n^T c) = +a
    pin.centerOfMass(robot.model, data, kin.q, np.zeros(robot.nv), vdot)
    assert n @ data.acom[0][:2] == pytest.approx(a, rel=1e-6)


def test_com_rows_of_a_polygon_follow_its_normals(standing):
    robot, kin, capacity = standing
    c = kin.data.com[0][:2]
    square = c + 0.03 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    geometry = ComPolygon("p", robot, square)
    rows = geometry.evaluate(robot, kin, 0.0)
    a = geometry.achievable_deceleration(rows, capacity)
    expected = capacity.com_rows(geometry.normals)
    np.testing.assert_allclose(a, expected)
    # JVRC-1's CoM is nearer the heels: least room for the ZMP behind it, which the back
    # edge's row (normal +x, the CoM moving backwards) needs to decelerate
    back = int(np.argmax(geometry.normals @ np.array([1.0, 0.0])))
    assert a[back] == a.min()


def test_joint_figures_are_the_torque_left_after_gravity_over_the_inertia(standing):
    robot, kin, capacity = standing
    data = robot.model.createData()
    nle = pin.rnea(robot.model, data, kin.q, np.zeros(robot.nv), np.zeros(robot.nv))
    for name in ("R_SHOULDER_P", "L_SHOULDER_R", "R_ELBOW_P", "WAIST_P"):
        j = 6 + robot.joint_index(name)
        a = capacity.joint[j]
        servo = 2 * robot.limits.v_max[j - 6] / (VELOCITY_REVERSAL_PERIODS * DT)
        if a < servo:
            # driving joint j alone at a against gravity takes the whole torque limit (RNEA)
            vdot = np.zeros(robot.nv)
            vdot[j] = a * np.sign(nle[j])  # the direction in which gravity resists
            tau = pin.rnea(robot.model, data, kin.q, np.zeros(robot.nv), vdot)
            assert abs(tau[j]) == pytest.approx(robot.limits.tau_max[j - 6], rel=1e-9)
        else:
            assert a == pytest.approx(servo)
    # the base and the legs (they carry the feet) have no figure (no budget); the wrist is
    # servo-limited
    legs = [6 + robot.joint_index(f"{s}_{j}") for s in "LR"
            for j in ("HIP_P", "HIP_R", "HIP_Y", "KNEE", "ANKLE_R", "ANKLE_P")]
    assert np.isinf(capacity.joint[:6]).all() and np.isinf(capacity.joint[legs]).all()
    wrist = robot.joint_index("R_WRIST_Y")
    assert capacity.joint[6 + wrist] == pytest.approx(
        2 * robot.limits.v_max[wrist] / (VELOCITY_REVERSAL_PERIODS * DT))


def test_row_figures_combine_the_joints_in_the_inscribed_ellipsoid(standing):
    robot, kin, capacity = standing
    bounds = JointPositionBounds("j", robot, ["R_SHOULDER_P", "R_ELBOW_P"])
    rows = bounds.evaluate(robot, kin, 0.0)
    a = bounds.achievable_deceleration(rows, capacity)
    i, k = 6 + robot.joint_index("R_SHOULDER_P"), 6 + robot.joint_index("R_ELBOW_P")
    np.testing.assert_allclose(a, capacity.joint[[i, k, i, k]])
    # the joint rows' shortcut gives the general figure bit for bit (J selects one joint)
    np.testing.assert_array_equal(a, capacity.along(rows.J))
    J = np.zeros((1, robot.nv))
    J[0, [i, k]] = 0.3, -0.2
    both = capacity.along(J)[0]
    single = max(0.3 * capacity.joint[i], 0.2 * capacity.joint[k])
    assert single < both < 0.3 * capacity.joint[i] + 0.2 * capacity.joint[k]


def test_the_builder_gives_every_constraint_its_figure():
    cfg = {"tasks": {"posture": {"type": "posture", "kp": 10.0}},
           "constraints": {"arm": {"type": "joint_position", "joints": ["R_ELBOW_P"],
                                   "formulation": {"type": "adaptive_gains", "h_d": 0.1}}}}
    controller = build_controller(cfg)
    robot, builder = controller.robot, controller.builder
    kin = update_dynamics(robot, make_kinematics(robot, robot.q_reference.copy(),
                                                 np.zeros(robot.nv)))
    problem = builder.build(kin, 0.0)
    (arm, _), (balance, _), (limits, _) = problem.constraint_rows
    j = 6 + robot.joint_index("R_ELBOW_P")
    np.testing.assert_allclose(arm.a_max, builder.capacity.joint[j])
    others = [6 + robot.joint_index(n) for n in builder.constraints[2].geometry.joints]
    np.testing.assert_allclose(limits.a_max, builder.capacity.joint[others + others])
    np.testing.assert_allclose(balance.a_max, builder.capacity.com_rows(
        builder.constraints[1].geometry.normals))


def test_rows_with_a_max_keep_every_other_field(standing):
    robot, kin, capacity = standing
    rows = JointPositionBounds("j", robot, ["R_ELBOW_P"]).evaluate(robot, kin, 0.0)
    a = np.array([1.0, 2.0])
    out = rows.with_a_max(a)
    assert out.a_max is a
    assert all(getattr(out, f.name) is getattr(rows, f.name)
               for f in dataclasses.fields(rows) if f.name != "a_max")


def test_rows_that_move_no_counted_joint_have_no_figure(standing):
    robot, _, capacity = standing
    J = np.zeros((3, robot.nv))
    J[0, 2] = 1.0  # the base alone
    J[1, 6 + robot.joint_index("L_KNEE")] = 1.0  # a leg alone
    J[2, [6 + robot.joint_index("L_KNEE"), 6 + robot.joint_index("R_ELBOW_P")]] = 1.0, 0.5
    a = capacity.along(J)
    assert np.isinf(a[:2]).all()
    # a row moving the arm and a leg counts the arm alone
    assert a[2] == pytest.approx(0.5 * capacity.joint[6 + robot.joint_index("R_ELBOW_P")])


def test_a_stance_legs_limit_rows_stay_out_of_the_qp_far_from_their_limits():
    # the default joint-limit rows bound the legs too; with a zero figure there, the budget's
    # early activation (hd^2 >= a_max h) put them in the QP at any approach, anywhere in the
    # range (com_polygon_moving_004: 11-15 leg rows toggling in and out, 1.7 rad from a limit)
    controller = build_controller({"tasks": {"posture": {"type": "posture", "kp": 10.0}}})
    robot, builder = controller.robot, controller.builder
    v = np.zeros(robot.nv)
    legs = [n for n in robot.joint_names if n.split("_")[1] in ("HIP", "KNEE", "ANKLE")]
    for n in legs:
        v[6 + robot.joint_index(n)] = -0.05  # every leg joint moving down, slowly
    kin = update_dynamics(robot, make_kinematics(robot, robot.q_reference.copy(), v))
    builder.reset(kin)
    problem = builder.build(kin, 0.0)
    pairs = [p.name for p in builder.constraints]
    rows, frows = problem.constraint_rows[pairs.index("joint_limits")]
    leg_rows = [i for i, r in enumerate(rows.row_names) if r.split(":")[0] in legs]
    far = [i for i in leg_rows if rows.h[i] > 0.2 and rows.hd[i] < 0.0]
    assert len(far) >= 10
    assert not frows.active[far].any(), [rows.row_names[i] for i in far if frows.active[i]]
