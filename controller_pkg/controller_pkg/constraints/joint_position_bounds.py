"""Joint position bounds (eq. 5): a lower and an upper row per joint."""

from collections.abc import Mapping, Sequence

import numpy as np

from controller_pkg.constraints.acceleration_capacity import AccelerationCapacity
from controller_pkg.constraints.bound import Bound
from controller_pkg.constraints.constraint import (
    ColumnSelection,
    ConstraintGeometry,
    ConstraintKind,
    ConstraintRows,
)
from controller_pkg.constraints.validation import (
    check_keys,
    get_str_list,
    get_vector,
    joint_indices,
)
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel

#: Range of a bound set at run time [the geometry's unit].
BOUND_LIMITS = (-2 * np.pi, 2 * np.pi)


class JointPositionBounds(ConstraintGeometry):
    r"""Keep joints inside [q_min + margin, q_max - margin].

    Rows are the lower bounds of ``joints`` (s = +1) then their upper bounds (s = -1):

    .. math:: h = s (q_j - b(t)), \quad \ddot h = s\, \dot v_{6+j} - s\, \ddot b = J \dot v

    (ramps have bdd = 0, so the drift is 0).

    Args:
        name: constraint name.
        robot: the robot model.
        joints: names of the bounded joints.
        q_min: lower bounds in [rad], shape (n,) or scalar; default the URDF limits.
        q_max: upper bounds in [rad], shape (n,) or scalar; default the URDF limits.
        margin: shrinks both bounds inwards, in [rad] (scalar or shape (n,)), >= 0.
    """

    kind = ConstraintKind.POSITION
    geometry_name = "joint_position"

    def __init__(
        self, name: str, robot: RobotModel, joints: Sequence[str], *, q_min=None, q_max=None,
        margin=0.0,
    ):
        joints = list(joints)
        idx = joint_indices(robot, joints, name)
        n = len(joints)

        def vec(value, default, field):
            if value is None:
                value = default
            arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
            if not np.all(np.isfinite(arr)):
                raise ConstraintDefinitionError(
                    f"{name}.{field}", f"limits must be finite (URDF gives {arr}); set them"
                )
            return arr

        lo = vec(q_min, robot.limits.q_min[idx], "q_min")
        hi = vec(q_max, robot.limits.q_max[idx], "q_max")
        margin = vec(margin, 0.0, "margin")
        if np.any(margin < 0.0):
            raise ConstraintDefinitionError(f"{name}.margin", f"must be >= 0, got {margin}")
        lo, hi = lo + margin, hi - margin
        if np.any(lo >= hi):
            bad = [joints[i] for i in np.flatnonzero(lo >= hi)]
            raise ConstraintDefinitionError(
                f"{name}.margin", f"empty range after the margin for joints {bad}"
            )
        super().__init__(name, Bound(np.concatenate([lo, hi]), name, BOUND_LIMITS))
        self.joints = tuple(joints)
        self._iq = 7 + np.concatenate([idx, idx])
        self._iv = 6 + np.concatenate([idx, idx])
        self._sign = np.concatenate([np.ones(n), -np.ones(n)])
        J = np.zeros((2 * n, robot.nv))
        J[np.arange(2 * n), self._iv] = self._sign
        J.flags.writeable = False
        self._J = J
        self.column_selection = ColumnSelection(self._iv.copy(), self._sign.copy())
        self._drift = np.zeros(2 * n)
        self._drift.flags.writeable = False
        self._names = tuple(f"{j}:lower" for j in joints) + tuple(f"{j}:upper" for j in joints)

    @classmethod
    def from_config(cls, name: str, robot: RobotModel, cfg: Mapping) -> "JointPositionBounds":
        """Build from ``{joints: [names], q_min?, q_max?, margin?: 0}`` (bounds in [rad])."""
        check_keys(cfg, ("joints", "q_min", "q_max", "margin"), name)
        joints = get_str_list(cfg, "joints", name)
        n = len(joints)
        return cls(
            name, robot, joints,
            q_min=get_vector(cfg, "q_min", name, n, default=None),
            q_max=get_vector(cfg, "q_max", name, n, default=None),
            margin=get_vector(cfg, "margin", name, n, default=0.0),
        )

    def achievable_deceleration(self, rows: ConstraintRows,
                                capacity: AccelerationCapacity) -> np.ndarray:
        """Each row's joint figure: J selects one joint (+-1), so ||J (.) a||_2 is a_j itself."""
        del rows
        return capacity.joint[self._iv]

    def evaluate(self, robot: RobotModel, kin: KinematicsState, t: float) -> ConstraintRows:
        """Rows at ``kin`` and time ``t`` in [s]; shapes (2n,) and J (2n, nv)."""
        b, bd = self.bound.value(t), self.bound.rate(t)
        value = kin.q[self._iq]
        s = self._sign
        return ConstraintRows(
            kind=self.kind, h=s * (value - b), hd=s * (kin.v[self._iv] - bd), J=self._J,
            drift=self._drift, value=value, bound=b, bound_rate=bd, row_names=self._names,
            sign=s,
        )
