"""Base of tasks: a set-point objective on an acceleration-level quantity."""

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from controller_pkg.errors import TaskDefinitionError
from controller_pkg.fast_init import fast_init
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel


@fast_init
@dataclass(frozen=True)
class TaskTerms:
    r"""A task evaluated at the current state: the QP cost term it contributes.

    .. math:: \tfrac12 \sum_i w_i \, (J_i \dot v + \text{drift}_i - u_i)^2,
        \qquad u = -P e - D \dot e

    Attributes:
        J: task Jacobian, shape (m, nv).
        drift: :math:`\dot J v`, shape (m,).
        desired: desired task acceleration u, shape (m,).
        weight: weight of each row, shape (m,).
        error: task error e, shape (m,).
        error_rate: its time derivative, shape (m,).
        selection: for a task on joints (J selects columns of v, drift 0), the column indices
            of v, shape (m,), so that the QP adds a diagonal instead of a product; else None.
    """

    J: np.ndarray
    drift: np.ndarray
    desired: np.ndarray
    weight: np.ndarray
    error: np.ndarray
    error_rate: np.ndarray
    selection: np.ndarray | None = None


def _per_row(value, size: int, parameter: str, minimum: float = 0.0) -> np.ndarray:
    """A scalar or a vector of ``size`` finite values >= ``minimum``, as an array of ``size``."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,) or not np.all(np.isfinite(arr)) or np.any(arr < minimum):
        raise TaskDefinitionError(
            parameter, f"expected a finite scalar or {size} values >= {minimum}, got {value}"
        )
    return arr.copy()


def checked_point(target, parameter: str) -> np.ndarray:
    """A world point target: 3 finite values in [m], as a new array, or TaskDefinitionError."""
    target = np.asarray(target, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise TaskDefinitionError(parameter, "expected 3 finite values [m]")
    return target.copy()


class Task(ABC):
    r"""A task: error e of a quantity, its Jacobian J and drift, a PD law u = -P e - D ed.

    With ``max_error`` set (:meth:`set_max_error`), the error in the PD law is saturated to
    that norm, direction kept: a set-point far away (a hand target 1 m off) then pulls with
    P max_error at most instead of P |e|, 50 m/s^2 for a hand at P 50, which the robot's
    servos cannot follow and its feet cannot hold (JVRC-1 falls, with the balance constraint
    on or not). Close to the target (|e| <= max_error) the law is unchanged.

    Args:
        name: task name (unique in a controller).
        dim: number of rows m.
        kp: stiffness P in [1/s^2], scalar or shape (m,), >= 0.
        kd: damping D in [1/s], scalar or shape (m,), >= 0; default ``2 sqrt(kp)`` (critical).
        weight: cost weight, scalar or shape (m,), >= 0.
    """

    task_name: str = ""
    #: columns of v a joint-space task selects (see :class:`TaskTerms`), None otherwise
    selection: np.ndarray | None = None

    def __init__(self, name: str, dim: int, kp=10.0, kd=None, weight=1.0):
        self.name = name
        self.dim = dim
        self.set_gains(kp, kd)
        self.weight = _per_row(weight, dim, f"{name}.weight")
        self.max_error = None

    def set_gains(self, kp, kd=None) -> None:
        """Change P (and D; default critical damping ``2 sqrt(P)``)."""
        self.kp = _per_row(kp, self.dim, f"{self.name}.kp")
        if kd is None:
            self.kd = 2.0 * np.sqrt(self.kp)
        else:
            self.kd = _per_row(kd, self.dim, f"{self.name}.kd")

    def set_weight(self, weight) -> None:
        """Change the cost weight (scalar or per row, >= 0)."""
        self.weight = _per_row(weight, self.dim, f"{self.name}.weight")

    def set_max_error(self, max_error: float | None) -> None:
        """Saturate the error of the PD law at this norm in the task's unit (None: never)."""
        if max_error is not None and not (np.isfinite(max_error) and max_error > 0.0):
            raise TaskDefinitionError(f"{self.name}.max_error",
                                      f"must be > 0 (or null), got {max_error}")
        self.max_error = None if max_error is None else float(max_error)

    def terms(self, robot: RobotModel, kin: KinematicsState) -> TaskTerms:
        """The cost term of the task at the state held by ``kin``."""
        J, drift, e, ed = self.evaluate(robot, kin)
        pulled = e
        if self.max_error is not None:
            norm = math.sqrt(e.dot(e))  # np.linalg.norm's arithmetic, without its overhead
            if norm > self.max_error:
                pulled = e * (self.max_error / norm)
        u = -self.kp * pulled - self.kd * ed
        return TaskTerms(J, drift, u, self.weight, e, ed, self.selection)

    @abstractmethod
    def evaluate(self, robot: RobotModel, kin: KinematicsState):
        """(J (m, nv), drift (m,), e (m,), ed (m,)) at the state held by ``kin``."""

    def reset(self, robot: RobotModel, kin: KinematicsState) -> None:  # noqa: B027
        """Called when the controller (re)starts; tasks without a set-point use it as target."""
