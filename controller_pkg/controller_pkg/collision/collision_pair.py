"""Two collision bodies queried for distance each cycle, with their per-cycle cache."""

import numpy as np
import pinocchio as pin

from controller_pkg.collision.coal_distance import CoalDistance
from controller_pkg.collision.collision_body import CollisionBody
from controller_pkg.collision.distance_query import ENGINES, DistanceQuery, preferred_engine
from controller_pkg.collision.fcl_distance import FclDistance
from controller_pkg.collision.pair_cycle import pairs_kinematics
from controller_pkg.collision.pair_distance import PairDistance
from controller_pkg.collision.pair_kinematics import PairKinematics
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.kinematics import KinematicsState

_QUERIES: dict[str, type[DistanceQuery]] = {"coal": CoalDistance, "fcl": FclDistance}


def _frame(M: pin.SE3, P: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation of ``M`` times the 4x4 placement ``P`` (None: identity)."""
    if P is None:
        return M.rotation, M.translation
    H = M.homogeneous @ P
    return H[:3, :3], H[:3, 3]


class CollisionPair:
    """Two collision bodies and their distance engine, queried for distance each cycle.

    Args:
        body1: first body.
        body2: second body (the normal points from body 1 to body 2).
        engine: one of :data:`~controller_pkg.collision.distance_query.ENGINES`; "auto" (the
            default) is coal unless both bodies are BVH meshes (see
            :mod:`controller_pkg.collision.distance_query` for why).

    Attributes:
        engine: the engine in use, "coal" or "fcl".
        query: its :class:`~controller_pkg.collision.distance_query.DistanceQuery`.
    """

    def __init__(self, body1: CollisionBody, body2: CollisionBody, engine: str = "auto"):
        if body1.joint_id == body2.joint_id:
            raise ConstraintDefinitionError(
                f"{body1.name}/{body2.name}", "both bodies move with the same joint"
            )
        if engine not in ENGINES:
            raise ConstraintDefinitionError("engine", f"'{engine}' not in {list(ENGINES)}")
        self.body1, self.body2 = body1, body2
        self.engine = preferred_engine(body1.shape, body2.shape) if engine == "auto" else engine
        self.query = _QUERIES[self.engine](body1, body2)
        self._fcl = self.query if self.engine == "fcl" else None
        self._poses = None  # the poses of the last distance()
        self._fcl_poses = None  # the poses self._fcl holds, when it is not the engine
        self._last_normal = np.array([0.0, 0.0, 1.0])
        # 4x4 geometry placements in their joint frames, None when the identity (merged links)
        self._place = tuple(
            None if b.placement.isIdentity() else b.placement.homogeneous.copy()
            for b in (body1, body2)
        )
        self._posed = None  # the PairCycle whose poses the engine holds
        self._model = None  # the model the column masks below were built for
        self._cache = (0, None)  # (KinematicsState stamp, PairCycle)

    def _world_poses(self, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """4x4 world poses of the two geometries at ``data.oMi``."""
        H1 = data.oMi[self.body1.joint_id].homogeneous
        H2 = data.oMi[self.body2.joint_id].homogeneous
        P1, P2 = self._place
        return (H1 if P1 is None else H1 @ P1), (H2 if P2 is None else H2 @ P2)

    def _world_frames(self, data: pin.Data) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                      np.ndarray]:
        """(R1, t1, R2, t2): world rotations (3x3) and translations (3,) of the geometries.

        The values of :meth:`_world_poses`, without the 4x4 matrices of merged links.
        """
        P1, P2 = self._place
        R1, t1 = _frame(data.oMi[self.body1.joint_id], P1)
        R2, t2 = _frame(data.oMi[self.body2.joint_id], P2)
        return R1, t1, R2, t2

    def _fcl_query(self) -> FclDistance:
        """python-fcl on this pair at the poses of the last :meth:`distance` (cross-checks)."""
        if self._fcl is None:
            self._fcl = FclDistance(self.body1, self.body2)
        if self._fcl is not self.query and self._fcl_poses is not self._poses:
            if self._poses is not None:
                self._fcl.set_poses(*self._poses)
            self._fcl_poses = self._poses
        return self._fcl

    # python-fcl objects of the pair, kept for tests/bench/bench_distance_geometry.py, which
    # times the fcl query alone after a distance(); the controller does not use them.
    _o1 = property(lambda self: self._fcl_query()._o1)
    _o2 = property(lambda self: self._fcl_query()._o2)
    _request = property(lambda self: self._fcl_query()._request)

    def distance(self, data: pin.Data) -> PairDistance:
        """Signed distance and witness points at the placements held by ``data.oMi``."""
        self._poses = H1, H2 = self._world_poses(data)
        query = self.query
        query.set_poses(H1, H2)
        self._posed = None
        d, p1, p2 = query.query()
        p1, p2 = np.array(p1, dtype=float), np.array(p2, dtype=float)
        diff = p2 - p1
        norm = np.linalg.norm(diff)
        if norm > 1e-9:
            normal = diff / norm if d >= 0.0 else -diff / norm
            self._last_normal = normal
        else:  # touching: the witness points coincide, keep the last direction
            normal = self._last_normal
        return PairDistance(float(d), p1, p2, normal)

    def _masks(self, model: pin.Model) -> np.ndarray:
        """Rows [body 2, body 1]: 1 on the velocity columns of each body's joint's support."""
        if self._model is not model:
            masks = np.zeros((2, model.nv))
            for row, body in enumerate((self.body2, self.body1)):
                for k in model.supports[body.joint_id]:
                    if k > 0:
                        masks[row, model.idx_vs[k]:model.idx_vs[k] + model.nvs[k]] = 1.0
            self._mask_rows = masks
            self._model = model
        return self._mask_rows

    def kinematics(
        self, model: pin.Model, kin: KinematicsState, drift: str = "witness"
    ) -> tuple[PairKinematics, PairDistance]:
        """Distance query and pair kinematics at ``kin``, computed once per kinematics update.

        Constraints on the same pair (CollisionDistance and RelativeVelocity, which share their
        pairs through :meth:`CollisionBodies.pair`) share the query and the Jacobian row: the
        result is cached under ``kin.stamp`` (never cached when it is 0). ``drift`` is one of
        :data:`~controller_pkg.collision.drift.DRIFT_MODELS` (see
        :mod:`controller_pkg.collision.drift`); each model's drift is computed once per stamp
        too.

        Returns:
            (PairKinematics with the ``drift`` model's drift, the PairDistance).
        """
        return pairs_kinematics([self], model, kin, drift)[0]
