"""Joint velocity bounds (eq. 6): VELOCITY-kind rows, a lower and an upper one per joint."""

from collections.abc import Mapping, Sequence

import numpy as np

from controller_pkg.constraints.bound import Bound
from controller_pkg.constraints.constraint import (
    ColumnSelection,
    ConstraintGeometry,
    ConstraintKind,
    ConstraintRows,
)
from controller_pkg.constraints.validation import (
    check_keys,
    get_float,
    get_str_list,
    get_vector,
    joint_indices,
)
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel

#: Range of a bound set at run time [the geometry's unit].
BOUND_LIMITS = (-100.0, 100.0)


class JointVelocityBounds(ConstraintGeometry):
    r"""Keep joint velocities inside [-v_max, v_max] (bounds may move independently).

    Rows are the lower bounds (s = +1, initial bound -v_max) then the upper bounds (s = -1,
    initial bound +v_max); ``h`` is the velocity margin:

    .. math:: h = s (\dot q_j - b(t)), \quad \dot h = s\, \dot v_{6+j} - s\, \dot b = J \dot v
        + \text{drift}

    Args:
        name: constraint name.
        robot: the robot model.
        joints: names of the bounded joints.
        v_max: velocity limits in [rad/s], > 0, shape (n,) or scalar; default the URDF's.
        scale: factor in (0, 1] applied to the limits.
    """

    kind = ConstraintKind.VELOCITY
    geometry_name = "joint_velocity"

    def __init__(
        self, name: str, robot: RobotModel, joints: Sequence[str], v_max=None, scale: float = 1.0,
    ):
        joints = list(joints)
        idx = joint_indices(robot, joints, name)
        n = len(joints)
        vmax = robot.limits.v_max[idx] if v_max is None else v_max
        vmax = np.broadcast_to(np.asarray(vmax, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(vmax)) or np.any(vmax <= 0.0):
            raise ConstraintDefinitionError(
                f"{name}.v_max", f"must be finite and > 0 [rad/s], got {vmax}"
            )
        if not (np.isfinite(scale) and 0.0 < scale <= 1.0):
            raise ConstraintDefinitionError(f"{name}.scale", f"must be in (0, 1], got {scale}")
        vmax = vmax * scale
        super().__init__(name, Bound(np.concatenate([-vmax, vmax]), name, BOUND_LIMITS))
        self.joints = tuple(joints)
        self._iv = 6 + np.concatenate([idx, idx])
        self._sign = np.concatenate([np.ones(n), -np.ones(n)])
        J = np.zeros((2 * n, robot.nv))
        J[np.arange(2 * n), self._iv] = self._sign
        J.flags.writeable = False
        self._J = J
        self.column_selection = ColumnSelection(self._iv.copy(), self._sign.copy())
        self._nan = np.full(2 * n, np.nan)
        self._nan.flags.writeable = False
        self._names = tuple(f"{j}:lower" for j in joints) + tuple(f"{j}:upper" for j in joints)

    @classmethod
    def from_config(cls, name: str, robot: RobotModel, cfg: Mapping) -> "JointVelocityBounds":
        """Build from ``{joints: [names], v_max?: [rad/s], scale?: 1.0}``."""
        check_keys(cfg, ("joints", "v_max", "scale"), name)
        joints = get_str_list(cfg, "joints", name)
        v_max = get_vector(cfg, "v_max", name, len(joints), default=None)
        if v_max is not None and np.any(v_max <= 0.0):
            raise ConstraintDefinitionError(f"{name}.v_max", f"must be > 0, got {v_max}")
        scale = get_float(cfg, "scale", name, 1.0, low=0.0, high=1.0, low_open=True)
        return cls(name, robot, joints, v_max=v_max, scale=scale)

    def evaluate(self, robot: RobotModel, kin: KinematicsState, t: float) -> ConstraintRows:
        """Rows at ``kin`` and time ``t`` in [s]; shapes (2n,) and J (2n, nv)."""
        b, bd = self.bound.value(t), self.bound.rate(t)
        value = kin.v[self._iv]
        s = self._sign
        return ConstraintRows(
            kind=self.kind, h=s * (value - b), hd=self._nan, J=self._J, drift=-s * bd,
            value=value, bound=b, bound_rate=bd, row_names=self._names,
        )
