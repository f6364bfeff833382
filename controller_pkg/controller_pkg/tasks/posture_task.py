"""Posture task: actuated joints towards target positions."""

import fnmatch
from collections.abc import Mapping

import numpy as np

from controller_pkg.errors import TaskDefinitionError
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel
from controller_pkg.tasks.task import Task, _per_row

#: JVRC-1 posture weights: legs and waist 30x the arms. A uniform weight let the robot lean back
#: onto its heels in closed loop (TOOLCHAIN.md).
JVRC1_POSTURE_WEIGHTS = {"*_HIP_*": 30.0, "*_KNEE": 30.0, "*_ANKLE_*": 30.0, "WAIST_*": 30.0}


def joint_weights(robot: RobotModel, patterns: Mapping[str, float], default: float = 1.0):
    """Per-joint weights, shape (n_joints,), from fnmatch patterns on joint names (last wins)."""
    w = np.full(robot.n_joints, float(default))
    for pattern, value in patterns.items():
        matched = [i for i, n in enumerate(robot.joint_names) if fnmatch.fnmatchcase(n, pattern)]
        if not matched:
            raise TaskDefinitionError(
                f"joint_weights.{pattern}", f"matches no joint of {list(robot.joint_names)}"
            )
        w[matched] = float(value)
    return w


#: How far beyond a joint limit a posture target may be [rad].
MAX_LIMIT_EXCESS = 0.5


class PostureTask(Task):
    r"""Actuated joints to a target posture.

    .. math:: e = q_j - q_j^*, \quad \dot e = \dot q_j, \quad J = [0_{n \times 6} \; I_n],
        \quad \dot J v = 0

    Args:
        name: task name.
        robot: the robot model.
        target: target joint positions in [rad], shape (n_joints,) in the model's order, or a
            mapping name -> value over ``robot.q_reference``; default the robot's reference.
        kp: stiffness [1/s^2], scalar or per joint.
        kd: damping [1/s], default critical.
        weight: scalar weight multiplying ``joint_weight``.
        joint_weight: per-joint weights, shape (n_joints,) (see :func:`joint_weights`).
    """

    task_name = "posture"

    def __init__(self, name, robot: RobotModel, *, target=None, kp=10.0, kd=None, weight=1.0,
                 joint_weight=None):
        n = robot.n_joints
        jw = np.ones(n) if joint_weight is None else _per_row(joint_weight, n, f"{name}.joints")
        super().__init__(name, n, kp, kd, float(weight) * jw)
        self.robot = robot
        self._J = np.zeros((n, robot.nv))
        self._J[:, 6:] = np.eye(n)
        self._drift = np.zeros(n)
        self.selection = np.arange(6, 6 + n)
        self.set_target(robot.q_reference[7:] if target is None else target)

    def set_target(self, target) -> None:
        """New target: shape (n_joints,) in [rad], or a mapping joint name -> position.

        A mapping changes the joints it names; the others keep their current targets. A target
        may lie beyond a joint limit (the joint-limit constraint then holds the joint at its
        bound: the paper's IV-B drives the shoulder 0.26 rad past it) but not by more than
        MAX_LIMIT_EXCESS (TaskDefinitionError naming the joint): such a set-point is a mistake
        whose pull would dominate the whole posture.
        """
        if isinstance(target, Mapping):
            current = getattr(self, "target", None)
            full = (self.robot.q_reference[7:] if current is None else current).copy()
            for name, value in target.items():
                full[self.robot.joint_index(name)] = float(value)
            target = full
        target = np.asarray(target, dtype=float)
        if target.shape != (self.dim,) or not np.all(np.isfinite(target)):
            raise TaskDefinitionError(
                f"{self.name}.target", f"expected {self.dim} finite joint positions"
            )
        lim, excess = self.robot.limits, MAX_LIMIT_EXCESS
        out = np.flatnonzero((target < lim.q_min - excess) | (target > lim.q_max + excess))
        if out.size:
            i = int(out[0])
            raise TaskDefinitionError(
                f"{self.name}.target", f"{self.robot.joint_names[i]} = {target[i]:.4g} rad is "
                f"more than {excess} rad outside its limits [{lim.q_min[i]:.4g}, "
                f"{lim.q_max[i]:.4g}] rad"
                + (f" ({out.size} joints so far out)" if out.size > 1 else ""))
        self.target = target.copy()

    def evaluate(self, robot: RobotModel, kin: KinematicsState):
        """See :meth:`Task.evaluate`."""
        return self._J, self._drift, kin.q[7:] - self.target, kin.v[6:]
