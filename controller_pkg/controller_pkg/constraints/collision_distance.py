"""Distance between pairs of collision bodies (eq. 8), from python-fcl witness points."""

from collections.abc import Mapping, Sequence

import numpy as np

from controller_pkg.collision import (
    DRIFT_MODELS,
    SHAPES,
    CollisionBodies,
    CollisionPair,
    collision_bodies,
    pairs_rows,
)
from controller_pkg.constraints.bound import Bound
from controller_pkg.constraints.constraint import (
    ConstraintGeometry,
    ConstraintKind,
    ConstraintRows,
)
from controller_pkg.constraints.validation import check_keys, get_choice, get_vector
from controller_pkg.errors import ConstraintDefinitionError, NameNotFound
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel


def check_drift(name: str, drift: str) -> str:
    """Validate a drift model name."""
    if drift not in DRIFT_MODELS:
        raise ConstraintDefinitionError(f"{name}.drift", f"'{drift}' not in {list(DRIFT_MODELS)}")
    return drift


def make_pairs(
    name: str, robot: RobotModel, pairs: Sequence[Sequence[str]], shape: str,
    bodies: CollisionBodies | None,
) -> list[CollisionPair]:
    """CollisionPairs from ``[[body1, body2], ...]`` names (geometry or link names)."""
    if shape not in SHAPES:
        raise ConstraintDefinitionError(f"{name}.shape", f"'{shape}' not in {list(SHAPES)}")
    bodies = bodies or collision_bodies(robot, shape)
    if isinstance(pairs, str) or not pairs:
        raise ConstraintDefinitionError(f"{name}.pairs", "need a list of [body1, body2] pairs")
    out = []
    for k, pair in enumerate(pairs):
        if isinstance(pair, str) or len(pair) != 2 or not all(isinstance(b, str) for b in pair):
            raise ConstraintDefinitionError(
                f"{name}.pairs[{k}]", f"must be two body names, got {pair!r}"
            )
        try:
            out.append(bodies.pair(pair[0], pair[1]))
        except NameNotFound as exc:
            raise ConstraintDefinitionError(f"{name}.pairs[{k}]", str(exc)) from None
    return out

#: Range of a bound set at run time [the geometry's unit].
BOUND_LIMITS = (-0.5, 5.0)


class CollisionDistance(ConstraintGeometry):
    r"""Keep the distance of each body pair above delta_min (one row per pair).

    The normal n goes from the witness point on body 1 to the one on body 2; the point
    Jacobians are taken at the witness points (see :mod:`controller_pkg.collision` for the
    drift model):

    .. math:: h = \delta - \delta_{min}(t), \quad \ddot h = n^T (J_{p_2} - J_{p_1}) \dot v
        + \text{drift}

    Args:
        name: constraint name.
        robot: the robot model.
        pairs: ``[[body1, body2], ...]`` geometry or link names (e.g. WAIST_R_S, R_ELBOW_P_S).
        delta_min: minimal distance in [m], scalar or one per pair.
        shape: "convex" (hulls, default) or "bvh" (meshes).
        drift: "witness" (default: witness points fixed in their bodies plus the normal's
            rotation, measured by one more distance query; exact while the closest features
            stay the same), "points" (the normal of two body-fixed points: no extra query,
            wrong by |tangential velocity|^2 / delta on face features) or "numeric" (central
            difference of delta-dot with forward kinematics; reference, about 3x the cost).
            See :mod:`controller_pkg.collision`.
        bodies: collision bodies to use (default: the robot's shared ones for ``shape``).
    """

    kind = ConstraintKind.POSITION
    geometry_name = "distance"

    def __init__(
        self, name: str, robot: RobotModel, pairs: Sequence[Sequence[str]], delta_min=0.05, *,
        shape: str = "convex", drift: str = "witness", bodies: CollisionBodies | None = None,
    ):
        self.pairs = make_pairs(name, robot, pairs, shape, bodies)
        self.drift_model = check_drift(name, drift)
        m = len(self.pairs)
        dmin = np.broadcast_to(np.asarray(delta_min, dtype=float), (m,)).copy()
        if not np.all(np.isfinite(dmin)):
            raise ConstraintDefinitionError(f"{name}.delta_min", f"must be finite, got {dmin}")
        super().__init__(name, Bound(dmin, name, BOUND_LIMITS))
        self._names = tuple(f"{p.body1.name}/{p.body2.name}" for p in self.pairs)
        self.last_distances = []

    @classmethod
    def from_config(cls, name: str, robot: RobotModel, cfg: Mapping) -> "CollisionDistance":
        """Build from ``{pairs: [[b1, b2], ...], delta_min: [m], shape?, drift?}``."""
        check_keys(cfg, ("pairs", "delta_min", "shape", "drift"), name)
        if "pairs" not in cfg:
            raise ConstraintDefinitionError(f"{name}.pairs", "required field is missing")
        shape = get_choice(cfg, "shape", name, SHAPES, "convex")
        pairs = cfg["pairs"]
        m = len(pairs) if isinstance(pairs, list | tuple) else 1
        delta_min = get_vector(cfg, "delta_min", name, m)
        drift = get_choice(cfg, "drift", name, DRIFT_MODELS, "witness")
        return cls(name, robot, pairs, delta_min, shape=shape, drift=drift)

    def evaluate(self, robot: RobotModel, kin: KinematicsState, t: float) -> ConstraintRows:
        """Rows at ``kin`` and time ``t`` in [s]; shapes (pairs,) and J (pairs, nv)."""
        m = len(self.pairs)
        J = np.empty((m, robot.nv))
        value, rate, drift = np.empty(m), np.empty(m), np.empty(m)
        self.last_distances = pairs_rows(self.pairs, robot.model, kin, self.drift_model, J,
                                         value, rate, drift)
        b, bd = self.bound.value(t), self.bound.rate(t)
        return ConstraintRows(
            kind=self.kind, h=value - b, hd=rate - bd, J=J, drift=drift, value=value, bound=b,
            bound_rate=bd, row_names=self._names,
        )
