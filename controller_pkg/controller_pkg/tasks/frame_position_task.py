"""Frame position task: a point of a body to a world position."""

import numpy as np
import pinocchio as pin

from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel
from controller_pkg.tasks.task import Task, checked_point

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class FramePositionTask(Task):
    r"""Origin of a frame to a world position.

    .. math:: e = p(q) - p^*, \quad \dot e = J_p v, \quad
        \ddot e = J_p \dot v + \dot J_p v

    with :math:`J_p` the linear rows of the frame Jacobian in world-aligned axes and
    :math:`\dot J_p v` the frame's classical acceleration at :math:`\dot v = 0`.

    Args:
        name: task name.
        robot: the robot model.
        frame: frame name.
        target: world position in [m], shape (3,); None holds the position at reset.
        kp, kd, weight: see :class:`Task` (scalars or shape (3,)).
    """

    task_name = "frame_position"

    def __init__(self, name, robot: RobotModel, frame: str, *, target=None, kp=10.0, kd=None,
                 weight=1.0):
        super().__init__(name, 3, kp, kd, weight)
        self.frame = frame
        self.frame_id = robot.frame_id(frame)
        self.target = None if target is None else self._checked(target)

    def _checked(self, target) -> np.ndarray:
        return checked_point(target, f"{self.name}.target")

    def set_target(self, target) -> None:
        """New world position in [m], shape (3,)."""
        self.target = self._checked(target)

    def reset(self, robot: RobotModel, kin: KinematicsState) -> None:
        """Hold the current position when no target was given."""
        if self.target is None:
            self.target = kin.data.oMf[self.frame_id].translation.copy()

    def evaluate(self, robot: RobotModel, kin: KinematicsState):
        """See :meth:`Task.evaluate`."""
        model, data = robot.model, kin.data
        if self.target is None:
            self.reset(robot, kin)
        J = pin.getFrameJacobian(model, data, self.frame_id, _LWA)[:3]
        drift = pin.getFrameClassicalAcceleration(model, data, self.frame_id, _LWA).linear
        e = data.oMf[self.frame_id].translation - self.target
        return J, drift, e, J @ kin.v
