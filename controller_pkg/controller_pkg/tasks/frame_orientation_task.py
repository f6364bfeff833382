"""Frame orientation task: a body to a world orientation."""

import numpy as np
import pinocchio as pin

from controller_pkg.errors import TaskDefinitionError
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel
from controller_pkg.tasks.task import Task

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class FrameOrientationTask(Task):
    r"""Orientation of a frame to a world orientation :math:`R^*`.

    .. math:: e = \log_3(R R^{*T}), \quad \dot e \approx \omega = J_\omega v, \quad
        \ddot e \approx J_\omega \dot v + \dot J_\omega v

    (the error is the world-frame rotation vector; its rate is taken as the angular velocity,
    exact at the target). :math:`J_\omega` are the angular rows of the frame Jacobian in world
    axes.

    Args:
        name: task name.
        robot: the robot model.
        frame: frame name.
        target: world orientation, quaternion xyzw shape (4,) or rotation matrix (3, 3); None
            holds the orientation at reset.
        kp, kd, weight: see :class:`Task` (scalars or shape (3,)).
    """

    task_name = "frame_orientation"

    def __init__(self, name, robot: RobotModel, frame: str, *, target=None, kp=10.0, kd=None,
                 weight=1.0):
        super().__init__(name, 3, kp, kd, weight)
        self.frame = frame
        self.frame_id = robot.frame_id(frame)
        self.target = None if target is None else self._checked(target)

    def _checked(self, target) -> np.ndarray:
        target = np.asarray(target, dtype=float)
        if not np.all(np.isfinite(target)):
            raise TaskDefinitionError(f"{self.name}.target", "orientation must be finite")
        if target.shape == (4,):
            norm = np.linalg.norm(target)
            if abs(norm - 1.0) > 1e-3:
                raise TaskDefinitionError(
                    f"{self.name}.target", f"quaternion xyzw must have unit norm, got {norm}"
                )
            return pin.Quaternion(*(target[[3, 0, 1, 2]] / norm)).toRotationMatrix()
        if target.shape == (3, 3) and np.allclose(target @ target.T, np.eye(3), atol=1e-6):
            return target.copy()
        raise TaskDefinitionError(
            f"{self.name}.target", "expected a quaternion xyzw (4,) or a rotation matrix (3, 3)"
        )

    def set_target(self, target) -> None:
        """New world orientation: quaternion xyzw (4,) or rotation matrix (3, 3)."""
        self.target = self._checked(target)

    def reset(self, robot: RobotModel, kin: KinematicsState) -> None:
        """Hold the current orientation when no target was given."""
        if self.target is None:
            self.target = kin.data.oMf[self.frame_id].rotation.copy()

    def evaluate(self, robot: RobotModel, kin: KinematicsState):
        """See :meth:`Task.evaluate`."""
        model, data = robot.model, kin.data
        if self.target is None:
            self.reset(robot, kin)
        J = pin.getFrameJacobian(model, data, self.frame_id, _LWA)[3:]
        drift = pin.getFrameAcceleration(model, data, self.frame_id, _LWA).angular
        e = pin.log3(data.oMf[self.frame_id].rotation @ self.target.T)
        return J, drift, e, J @ kin.v
