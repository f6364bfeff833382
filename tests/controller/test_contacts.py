"""Foot contact rows: the sole twist, its drift and the corner Jacobians by finite differences."""

import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.contacts import FootContact
from controller_pkg.errors import ConfigurationError
from controller_pkg.kinematics import make_kinematics
from controller_pkg.robot_model import RobotModel


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def test_foot_contact_rows_match_finite_differences(robot):
    rng = np.random.default_rng(0)
    q = pin.integrate(robot.model, robot.q_reference, rng.normal(0, 0.1, robot.nv))
    v = rng.normal(0, 0.5, robot.nv)
    c = FootContact("left_foot", robot, "L_ANKLE_P_S", gamma=0.0)
    kin = make_kinematics(robot, q, v)
    rows = c.evaluate(robot, kin)
    eps = 1e-6

    def sole(qq):
        k = make_kinematics(robot, qq, v)
        return c.sole_placement(k), k

    # J v is the sole's local twist: compare with the finite difference of its placement
    Mp, _ = sole(pin.integrate(robot.model, q, v * eps))
    Mm, _ = sole(pin.integrate(robot.model, q, -v * eps))
    twist = pin.log6(Mm.actInv(Mp)).vector / (2 * eps)
    np.testing.assert_allclose(rows.J @ v, twist, atol=1e-5)
    # drift: d/dt (J v) along vdot = 0 equals -rhs (gamma = 0)
    rp = c.evaluate(robot, make_kinematics(robot, pin.integrate(robot.model, q, v * eps), v))
    rm = c.evaluate(robot, make_kinematics(robot, pin.integrate(robot.model, q, -v * eps), v))
    np.testing.assert_allclose((rp.J @ v - rm.J @ v) / (2 * eps), -rows.rhs, atol=1e-4)
    # corner velocity in the sole axes = sole twist transported to the corner
    Vs = rows.J @ v
    for k, corner in enumerate(c.corners):
        expected = Vs[:3] + np.cross(Vs[3:], corner)
        np.testing.assert_allclose(rows.force_jacobian[3 * k:3 * k + 3] @ v, expected, atol=1e-9)


def test_friction_rows_and_validation(robot):
    c = FootContact("lf", robot, "L_ANKLE_P_S", mu=0.5)
    f = np.tile([0.4, -0.4, 1.0], 4)  # on the pyramid's edge: |ft| = mu fz
    assert np.all(c._friction @ f >= -1e-12)
    assert np.any(c._friction @ np.tile([0.6, 0.0, 1.0], 4) < 0)  # outside
    assert np.any(c._friction @ np.tile([0.0, 0.0, -1.0], 4) < 0)  # pulling
    with pytest.raises(ConfigurationError, match="lf.mu"):
        FootContact("lf", robot, "L_ANKLE_P_S", mu=-0.1)
    with pytest.raises(ConfigurationError, match="lf.sole_half_size"):
        FootContact("lf", robot, "L_ANKLE_P_S", sole_half_size=(0.1, 0.0))
