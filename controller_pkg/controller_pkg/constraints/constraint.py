"""Base of constraint geometries: what a constraint *is*, apart from how it is enforced."""

import enum
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controller_pkg.constraints.acceleration_capacity import AccelerationCapacity
from controller_pkg.constraints.bound import Bound
from controller_pkg.fast_init import fast_init
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel


class ConstraintKind(enum.Enum):
    """Whether the geometry bounds a position-level quantity (15) or a velocity (16)."""

    POSITION = "position"
    VELOCITY = "velocity"


@fast_init
@dataclass(frozen=True)
class ConstraintRows:
    r"""A geometry evaluated at the current state, signed so that ``h >= 0`` is feasible.

    POSITION kind (eq. 15): ``h = s (value - bound)``, ``hd = s (J_value v - bound_rate)`` and

    .. math:: \ddot h = J \dot v + \text{drift}

    VELOCITY kind (eq. 16): ``h = s (rate - bound)`` is the velocity margin, ``hd`` is NaN
    (an acceleration is not measured), and :math:`\dot h = J \dot v + \text{drift}`.

    ``s`` is +1 for a lower bound (value >= bound) and -1 for an upper bound; ``J`` and
    ``drift`` already carry the sign and the bound's second derivative.

    Attributes:
        kind: POSITION or VELOCITY.
        h: constraint values, shape (m,), in the geometry's unit.
        hd: time derivatives of h, shape (m,) (NaN for VELOCITY kind).
        J: Jacobian of the second-level quantity w.r.t. vdot, shape (m, nv).
        drift: the part of the second-level quantity that does not depend on vdot, shape (m,).
        value: the unsigned constrained quantity (distance, joint position, ...), shape (m,).
        bound: the bound at this time, shape (m,).
        bound_rate: the bound's time derivative, shape (m,).
        row_names: one name per row, for messages and logs.
        a_max: the deceleration the robot can give each row this cycle in [unit/s^2], shape
            (m,) (:meth:`ConstraintGeometry.achievable_deceleration`); None: not known.
        sign: ``s`` of each row, shape (m,); None: +1 for every row.
    """

    kind: ConstraintKind
    h: np.ndarray
    hd: np.ndarray
    J: np.ndarray
    drift: np.ndarray
    value: np.ndarray
    bound: np.ndarray
    bound_rate: np.ndarray
    row_names: tuple[str, ...]
    a_max: np.ndarray | None = None
    sign: np.ndarray | None = None

    @property
    def bound_hd(self) -> np.ndarray:
        """The bound's own part of hd, ``-s bound_rate``, shape (m,): < 0 moving into the state."""
        return -self.bound_rate if self.sign is None else -self.sign * self.bound_rate

    def with_a_max(self, a_max: np.ndarray | None) -> "ConstraintRows":
        """The same rows carrying ``a_max`` (half the cost of ``dataclasses.replace``)."""
        return ConstraintRows(self.kind, self.h, self.hd, self.J, self.drift, self.value,
                              self.bound, self.bound_rate, self.row_names, a_max, self.sign)


class ColumnSelection(NamedTuple):
    r"""Rows whose Jacobian selects one entry of vdot each, always the same.

    .. math:: J_i \dot v = c_i\, \dot v_{j_i}

    The QP builder folds such rows into one two-sided row per entry (the bounds' max and min),
    half the rows for the solver (:class:`~controller_pkg.qp.column_fold.ColumnFold`).

    Attributes:
        columns: the entry j_i of vdot each row selects, shape (m,).
        coefficients: c_i, nonzero, shape (m,).
    """

    columns: np.ndarray
    coefficients: np.ndarray


class ConstraintGeometry(ABC):
    """A constraint's geometry: h, J_h, drift J_h-dot v and a (time-varying) bound.

    Subclasses set ``kind`` and ``geometry_name`` and implement :meth:`evaluate`. They validate
    their arguments in the constructor (raise ``ConstraintDefinitionError`` naming the field).
    A geometry whose every row is a constant multiple of one entry of vdot (joint bounds) says
    so in ``column_selection`` (its ``evaluate`` then returns that J, always).

    ``activation`` is the adaptive-gains activation rule that suits the geometry (what
    ``activation: auto`` gives it, :class:`~controller_pkg.formulations.AdaptiveGains`):
    ``"binding"`` (the binding entry: a continuous onset, the row then rests on its bound) for
    rows whose state the robot holds still once stopped, which are all but the CoM's;
    ``"margin"`` (the paper's) where the state sways about where the QP holds it and there is
    no room past the bound (:class:`~controller_pkg.constraints.ComPolygon`).

    Args:
        name: name of the constraint (unique in a controller).
        bound: the bound of each row, possibly time-varying.
    """

    kind: ConstraintKind = ConstraintKind.POSITION
    geometry_name: str = ""
    activation: str = "binding"
    #: which entry of vdot each row selects; None: rows of general Jacobians
    column_selection: ColumnSelection | None = None

    def __init__(self, name: str, bound: Bound):
        self.name = name
        self.bound = bound

    @property
    def n_rows(self) -> int:
        """Number of scalar rows."""
        return self.bound.size

    @abstractmethod
    def evaluate(self, robot: RobotModel, kin: KinematicsState, t: float) -> ConstraintRows:
        """Evaluate the geometry at the state held by ``kin`` and time ``t`` in [s]."""

    def achievable_deceleration(self, rows: ConstraintRows,
                                capacity: AccelerationCapacity) -> np.ndarray | None:
        """What the robot can give ``rows`` this cycle in [unit/s^2], (m,): J times the joints'."""
        return capacity.along(rows.J)

    def reset(self, robot: RobotModel, kin: KinematicsState) -> None:  # noqa: B027
        """Called when the controller (re)starts, at its first state; most have nothing to do."""
