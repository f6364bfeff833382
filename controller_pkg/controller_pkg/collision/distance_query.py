r"""The narrow phase of one body pair: two poses in, signed distance and witness points out.

.. math:: d = \|p_2 - p_1\| = \min_{x_1 \in B_1,\, x_2 \in B_2} \|x_2 - x_1\| \ \text{(apart)},
    \qquad d = -\min \{\|t\| : (B_1 + t) \cap B_2 = \emptyset\} \ \text{(penetrating)},
    \qquad p_2 - p_1 = d\, n

with p_i on the surface of body i and n the unit normal from body 1 to body 2.

Two engines implement it (:data:`ENGINES`); :func:`preferred_engine` picks one per pair:

* ``"coal"`` (:class:`~controller_pkg.collision.coal_distance.CoalDistance`) for every pair
  whose distance is a GJK/EPA problem: convex hulls and primitives.
* ``"fcl"`` (:class:`~controller_pkg.collision.fcl_distance.FclDistance`) for two BVH meshes,
  where python-fcl computes closed-form triangle-triangle distances in a BVH traversal (no
  GJK) and agrees with Pinocchio's mesh distance to 1e-6 m.

Why not python-fcl everywhere: its GJK (FCL 0.7, libccd back-end) stops on tests that do not
bound its error, and returned distances up to 0.19 m too large on JVRC-1's hulls (see
:mod:`controller_pkg.collision.fcl_distance`); no request setting reachable from python-fcl
changes that. Checking each of its answers (a support-function gap on both hulls, about
20 us in numpy) costs more than coal's whole query, which is also about twice as fast as
python-fcl's (3.3-3.6 us against 6.2-6.9 us with the placements set, on the waist-elbow pairs).
"""

import numpy as np

#: Distance engines of a pair: "auto" picks with :func:`preferred_engine`.
ENGINES = ("auto", "coal", "fcl")


def preferred_engine(shape1: str, shape2: str) -> str:
    """The engine for two bodies of shapes "convex", "bvh" or "primitive": see the module."""
    return "fcl" if shape1 == shape2 == "bvh" else "coal"


class DistanceQuery:
    """Base class of the engines: holds the two geometries and their last poses.

    Attributes:
        engine: "coal" or "fcl".
        fallbacks: queries the engine answered only on a second try, with looser settings
            (see :mod:`.coal_distance`); 0 for an engine that has none.
    """

    engine = ""
    fallbacks = 0

    def set_poses(self, H1: np.ndarray, H2: np.ndarray) -> None:
        """Place both geometries at world poses H1, H2 (4x4)."""
        raise NotImplementedError

    def set_pose1(self, R1: np.ndarray, t1: np.ndarray) -> None:
        """Place body 1's geometry at rotation R1 (3x3) and translation t1 (3,) in the world."""
        raise NotImplementedError

    def set_pose2(self, R2: np.ndarray, t2: np.ndarray) -> None:
        """Place body 2's geometry at rotation R2 (3x3) and translation t2 (3,) in the world."""
        raise NotImplementedError

    def query(self) -> tuple[float, np.ndarray, np.ndarray]:
        """Signed distance in [m] and witness points p1, p2 (world, shape (3,)) at the poses set.

        p1 and p2 are new arrays, owned by the caller.
        """
        raise NotImplementedError


def fallback_count(pairs) -> int:
    """Fallbacks of the distinct queries of ``pairs`` (constraints may share a pair)."""
    return sum({id(p.query): p.query.fallbacks for p in pairs}.values())
