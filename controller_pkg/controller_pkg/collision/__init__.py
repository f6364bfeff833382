r"""Collision bodies, their distance queries, and the kinematics of the pair distance.

A pair of bodies (:class:`CollisionPair`) is queried for its signed distance and witness
points p1, p2 with the unit normal n from p1 to p2 (:mod:`.distance_query`: coal for hulls
and primitives, python-fcl for BVH meshes), and the distance is taken as that of the two
witness points (the model of mc_rtc's collision constraint, jrl-umi3218/Tasks
``SelfCollisionConstr``):

.. math:: \delta = n^T (p_2 - p_1), \quad \dot\delta = n^T (v_2 - v_1) = J v, \quad
    \ddot\delta = J \dot v + \text{drift}

where v_i is the velocity of the point of body i at p_i. The Jacobian is exact for any pair of
convex bodies: the witness points slide on the surfaces, but orthogonally to n. The drift
models are in :mod:`.drift`.

Bodies (:class:`CollisionBodies`) are the collision geometry of one Pinocchio geometry object
(``WAIST_R_S_0``) or of a whole link (``WAIST_R_S``, merged); meshes become convex hulls
(about 1.5 us a query, underestimates the mesh distance) or BVH meshes (exact, about 40x
slower). The results are cached per :class:`~controller_pkg.kinematics.KinematicsState` stamp
on the (shared, see :meth:`CollisionBodies.pair`) pairs, so constraints on the same pairs pay
once.
"""

from controller_pkg.collision.coal_distance import CoalDistance
from controller_pkg.collision.collision_bodies import CollisionBodies, collision_bodies
from controller_pkg.collision.collision_body import CollisionBody
from controller_pkg.collision.collision_pair import CollisionPair
from controller_pkg.collision.distance_query import (
    ENGINES,
    DistanceQuery,
    fallback_count,
    preferred_engine,
)
from controller_pkg.collision.drift import (
    DELTA_FLOOR,
    DRIFT_MODELS,
    NORMAL_STEP,
    ROTATION_ARM,
    numeric_drift,
    pair_rate,
)
from controller_pkg.collision.fcl_distance import FclDistance
from controller_pkg.collision.pair_cycle import pairs_kinematics, pairs_rows
from controller_pkg.collision.pair_distance import PairDistance
from controller_pkg.collision.pair_kinematics import (
    PairKinematics,
    pair_kinematics,
    point_pair_kinematics,
)
from controller_pkg.collision.shapes import SHAPES, coal_bvh, convex_hull, fcl_bvh, fcl_convex
from controller_pkg.collision.vectors import cross

__all__ = [
    "DELTA_FLOOR",
    "DRIFT_MODELS",
    "ENGINES",
    "NORMAL_STEP",
    "ROTATION_ARM",
    "SHAPES",
    "CoalDistance",
    "CollisionBodies",
    "CollisionBody",
    "CollisionPair",
    "DistanceQuery",
    "FclDistance",
    "PairDistance",
    "PairKinematics",
    "coal_bvh",
    "collision_bodies",
    "convex_hull",
    "cross",
    "fallback_count",
    "fcl_bvh",
    "fcl_convex",
    "numeric_drift",
    "pair_kinematics",
    "pair_rate",
    "pairs_kinematics",
    "pairs_rows",
    "point_pair_kinematics",
    "preferred_engine",
]
