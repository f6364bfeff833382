"""Centre-of-mass task."""

import numpy as np

from controller_pkg.errors import TaskDefinitionError
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel
from controller_pkg.tasks.task import Task, checked_point


class ComTask(Task):
    r"""Centre of mass to a world position (all three axes, or a subset).

    .. math:: e = c(q) - c^*, \quad \dot e = J_c v, \quad \ddot e = J_c \dot v + \dot J_c v

    Args:
        name: task name.
        robot: the robot model.
        target: world position in [m], shape (3,); None holds the CoM at reset.
        axes: which of x, y, z are controlled, e.g. (0, 1) for the horizontal CoM.
        kp, kd, weight: see :class:`Task` (scalars or one per axis).
    """

    task_name = "com"

    def __init__(self, name, robot: RobotModel, *, target=None, axes=(0, 1, 2), kp=10.0, kd=None,
                 weight=1.0):
        axes = tuple(int(a) for a in axes)
        if not axes or len(set(axes)) != len(axes) or not set(axes) <= {0, 1, 2}:
            raise TaskDefinitionError(f"{name}.axes", f"distinct values in {{0, 1, 2}}: {axes}")
        super().__init__(name, len(axes), kp, kd, weight)
        self.axes = np.array(axes)
        self.target = None if target is None else self._checked(target)

    def _checked(self, target) -> np.ndarray:
        return checked_point(target, f"{self.name}.target")

    def set_target(self, target) -> None:
        """New CoM position in [m], shape (3,) (uncontrolled axes ignored)."""
        self.target = self._checked(target)

    def reset(self, robot: RobotModel, kin: KinematicsState) -> None:
        """Hold the current CoM when no target was given."""
        if self.target is None:
            self.target = kin.data.com[0].copy()

    def evaluate(self, robot: RobotModel, kin: KinematicsState):
        """See :meth:`Task.evaluate`."""
        data = kin.data
        if self.target is None:
            self.reset(robot, kin)
        ax = self.axes
        return (data.Jcom[ax], data.acom[0][ax], (data.com[0] - self.target)[ax],
                data.vcom[0][ax])
