"""Kinematic quantities of the robot at one state, computed once per cycle and shared."""

import itertools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from controller_pkg.robot_model import RobotModel


@dataclass
class KinematicsState:
    """A Pinocchio data with everything the tasks and constraints read, at (q, v).

    After :func:`update_kinematics`, ``data`` holds: joint and frame placements, joint
    velocities and classical accelerations at ``vdot = 0`` (so frame accelerations are the drift
    terms J-dot v), joint Jacobians (``computeJointJacobians``) and their time variation
    (``computeJointJacobiansTimeVariation``), the CoM ``data.com[0]``, its velocity
    ``data.vcom[0]``, its drift ``data.acom[0]`` (at vdot = 0) and Jacobian ``data.Jcom``.
    Frame Jacobians are then cheap: ``pin.getFrameJacobian(model, data, fid, ref)``.

    Attributes:
        q: configuration, shape (nq,).
        v: velocity, shape (nv,).
        data: the Pinocchio data, updated in place each cycle.
        stamp: a number unique to each :func:`update_kinematics` call (over every state of the
            process), 0 before the first one. Per-cycle caches key on it (e.g. the collision
            pairs' kinematics shared by several constraints); whoever modifies ``data`` outside
            :func:`update_kinematics` must set it to 0 (or a fresh :func:`next_stamp`).
    """

    q: np.ndarray
    v: np.ndarray
    data: pin.Data
    stamp: int = 0


_STAMPS = itertools.count(1)


def next_stamp() -> int:
    """A new, never used KinematicsState stamp."""
    return next(_STAMPS)


def update_kinematics(robot: RobotModel, kin: KinematicsState, q: np.ndarray, v: np.ndarray,
                      dynamics: bool = False):
    """Recompute ``kin`` at (q, v) in place and return it.

    With ``dynamics`` the terms of :func:`update_dynamics` are filled too, in one pass
    (``computeAllTerms``: about 10 us less than kinematics then dynamics).
    """
    model, data = robot.model, kin.data
    kin.q, kin.v = q, v
    kin.stamp = next(_STAMPS)
    if dynamics:
        # placements, velocities, accelerations at vdot = 0, J, M, nle, com, vcom, Jcom
        pin.computeAllTerms(model, data, q, v)
    else:
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.computeJointJacobians(model, data)  # at the placements just computed
        pin.jacobianCenterOfMass(model, data, False)  # reuses the joint Jacobians above
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    pin.updateFramePlacements(model, data)
    # com, vcom and acom (at vdot = 0) from the placements, velocities and accelerations above
    pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
    return kin


def make_kinematics(robot: RobotModel, q: np.ndarray, v: np.ndarray) -> KinematicsState:
    """A fresh KinematicsState at (q, v)."""
    return update_kinematics(robot, KinematicsState(q, v, robot.model.createData()), q, v)


def update_dynamics(robot: RobotModel, kin: KinematicsState):
    r"""Add the terms of the equation of motion to ``kin`` (after :func:`update_kinematics`).

    Fills ``data.M`` (joint-space inertia, symmetric, shape (nv, nv)) and ``data.nle``
    (Coriolis, centrifugal and gravity terms :math:`N(q, v)`, shape (nv,)) at ``(kin.q, kin.v)``.
    Kept apart from :func:`update_kinematics` so that kinematic-only users do not pay for it.
    """
    model, data = robot.model, kin.data
    pin.crba(model, data, kin.q)  # the Python binding of Pinocchio 4 fills the whole matrix
    pin.nonLinearEffects(model, data, kin.q, kin.v)
    return kin
