"""Relative velocity of body pairs along their separation normal (the paper's IV-C)."""

from collections.abc import Mapping, Sequence

import numpy as np

from controller_pkg.collision import (
    DRIFT_MODELS,
    SHAPES,
    CollisionBodies,
    pairs_rows,
)
from controller_pkg.constraints.bound import Bound
from controller_pkg.constraints.collision_distance import check_drift, make_pairs
from controller_pkg.constraints.constraint import (
    ConstraintGeometry,
    ConstraintKind,
    ConstraintRows,
)
from controller_pkg.constraints.validation import check_keys, get_choice, get_vector
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel

#: Range of a bound set at run time [the geometry's unit].
BOUND_LIMITS = (-10.0, 10.0)


class RelativeVelocity(ConstraintGeometry):
    r"""Bound the rate of change of the distance of body pairs: VELOCITY-kind rows.

    The quantity is :math:`\dot\delta = n^T (\dot p_2 - \dot p_1)` (negative when the bodies
    approach), bounded below by ``min_rate`` (s = +1, e.g. -0.05 m/s: approach at 5 cm/s at
    most) and, when given, above by ``max_rate`` (s = -1). Rows: every pair's lower row, then
    every pair's upper row.

    .. math:: h = s (\dot\delta - b(t)), \quad \dot h = s\, n^T (J_{p_2} - J_{p_1}) \dot v
        + s (\text{drift}_\delta - \dot b)

    Args:
        name: constraint name.
        robot: the robot model.
        pairs: ``[[body1, body2], ...]`` geometry or link names.
        min_rate: lower bound of delta-dot in [m/s] (scalar or one per pair), < 0 allows
            approach.
        max_rate: optional upper bound in [m/s] (scalar or one per pair), > min_rate.
        shape: "convex" or "bvh".
        drift: "witness" (default), "points" or "numeric", as for :class:`CollisionDistance`
            (the pair kinematics are shared with a CollisionDistance on the same pairs).
        bodies: collision bodies to use (default: the robot's shared ones).
    """

    kind = ConstraintKind.VELOCITY
    geometry_name = "relative_velocity"

    def __init__(
        self, name: str, robot: RobotModel, pairs: Sequence[Sequence[str]], *, min_rate=-0.05,
        max_rate=None, shape: str = "convex", drift: str = "witness",
        bodies: CollisionBodies | None = None,
    ):
        self.pairs = make_pairs(name, robot, pairs, shape, bodies)
        self.drift_model = check_drift(name, drift)
        m = len(self.pairs)
        lo = np.broadcast_to(np.asarray(min_rate, dtype=float), (m,)).copy()
        bounds, signs = [lo], [np.ones(m)]
        names = [f"{p.body1.name}/{p.body2.name}:lower" for p in self.pairs]
        if max_rate is not None:
            hi = np.broadcast_to(np.asarray(max_rate, dtype=float), (m,)).copy()
            if np.any(hi <= lo):
                raise ConstraintDefinitionError(
                    f"{name}.max_rate", f"must be > min_rate {lo}, got {hi}"
                )
            bounds.append(hi)
            signs.append(-np.ones(m))
            names += [f"{p.body1.name}/{p.body2.name}:upper" for p in self.pairs]
        b0 = np.concatenate(bounds)
        if not np.all(np.isfinite(b0)):
            raise ConstraintDefinitionError(f"{name}.min_rate", f"must be finite, got {b0}")
        super().__init__(name, Bound(b0, name, BOUND_LIMITS))
        self._sign = np.concatenate(signs)
        self._reps = len(bounds)
        self._names = tuple(names)
        self._nan = np.full(b0.size, np.nan)
        self._nan.flags.writeable = False

    @classmethod
    def from_config(cls, name: str, robot: RobotModel, cfg: Mapping) -> "RelativeVelocity":
        """Build from ``{pairs, min_rate: [m/s], max_rate?: [m/s], shape?, drift?}``."""
        check_keys(cfg, ("pairs", "min_rate", "max_rate", "shape", "drift"), name)
        if "pairs" not in cfg:
            raise ConstraintDefinitionError(f"{name}.pairs", "required field is missing")
        pairs = cfg["pairs"]
        m = len(pairs) if isinstance(pairs, list | tuple) else 1
        return cls(
            name, robot, pairs,
            min_rate=get_vector(cfg, "min_rate", name, m),
            max_rate=get_vector(cfg, "max_rate", name, m, default=None),
            shape=get_choice(cfg, "shape", name, SHAPES, "convex"),
            drift=get_choice(cfg, "drift", name, DRIFT_MODELS, "witness"),
        )

    def evaluate(self, robot: RobotModel, kin: KinematicsState, t: float) -> ConstraintRows:
        """Rows at ``kin`` and time ``t`` in [s]; shapes (rows,) and J (rows, nv)."""
        m = len(self.pairs)
        J = np.empty((m, robot.nv))
        rate, drift = np.empty(m), np.empty(m)
        pairs_rows(self.pairs, robot.model, kin, self.drift_model, J, np.empty(m), rate, drift)
        if self._reps > 1:
            J, rate, drift = np.vstack([J, J]), np.tile(rate, 2), np.tile(drift, 2)
        s = self._sign
        b, bd = self.bound.value(t), self.bound.rate(t)
        return ConstraintRows(
            kind=self.kind, h=s * (rate - b), hd=self._nan, J=s[:, None] * J,
            drift=s * (drift - bd), value=rate, bound=b, bound_rate=bd, row_names=self._names,
        )
