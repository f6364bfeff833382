r"""python-fcl as a distance engine, and where it is wrong.

Used for pairs of BVH meshes (see :mod:`controller_pkg.collision.distance_query`). For convex
shapes python-fcl 0.7 (FCL 0.7.0, libccd back-end) runs GJK in ``_ccdDist``
(``narrowphase/detail/convexity_based_algorithm/gjk_libccd-inl.h``), which stops on two
tests that are not a convergence test, with ``distance_tolerance`` = 1e-6:

1. Having found the support point v of the Minkowski difference :math:`B_1 \ominus B_2`
   towards the origin from the simplex's closest point c, it returns :math:`\|c\|` when
   :math:`|\|v\| - \|c\|| < 10^{-6}`: v as far from the origin as c, not as far *along*
   :math:`-c/\|c\|`, which is what bounds the error
   (:math:`\|c\| - d \le \|c\| - v^T c / \|c\|`). A support point of the same norm in another
   direction stops the search at once, typically the mirror image of c for left/right
   symmetric links. Minimal case: tetrahedra A = {(1,0,1), (-1,0,-1), (1,-1,-1), (-1,-1,1)},
   B = {(-1,3,1), (1,3,-1), (1,4,1), (-1,4,-1)} (edges crossed, 3 m apart): fcl returns
   sqrt(13) = 3.606 with both witness points at vertices ((1,0,1), (-1,3,1)); the next support
   point (-1,0,-1) - (1,3,-1) has the same norm. On JVRC-1, L_SHOULDER_P_S / R_SHOULDER_P_S
   at the reference posture: fcl 0.282633 m, exact 0.278175 m (+4.5 mm, the gap left is
   17.7 mm); that pair is wrong at every sample. Over 1e5 random configurations of the 553
   pairs (tests/bench/bench_fcl_vs_coal.py) 0.42 % of the answers apart are off by more
   than 1e-6 m, in 531 pairs, up to +0.19 m (R_HIP_Y_S / L_SHOULDER_Y_S: 0.629 m for
   0.436 m, the next support point 2.3e-7 m off the same norm).
2. It also returns when the simplex's distance improved by less than 1e-6 in one iteration,
   which on slowly converging pairs (nearly parallel faces, curved primitives) stops up to
   0.2 mm away on JVRC-1's hulls (15 um for a sphere and a box).

Both errors are overestimates, so a distance constraint lets the bodies closer than its bound.
Its EPA (penetrating bodies) agrees with coal's and with separating axes to 1e-6 m.
No setting fixes it from Python: python-fcl exposes neither ``distance_tolerance`` nor the
iteration limit, and passes ``gjk_solver_type`` as the third argument of the C++
``DistanceRequest`` constructor, which is ``rel_err``: the solver stays GST_LIBCCD whatever
is asked (GST_INDEP only sets rel_err = 1).
"""

import warnings

import fcl
import numpy as np

from controller_pkg.collision.collision_body import CollisionBody
from controller_pkg.collision.distance_query import DistanceQuery


class FclDistance(DistanceQuery):
    """python-fcl distance of two bodies' ``geometry``, signed, with nearest points.

    Args:
        body1: first body.
        body2: second body.
    """

    engine = "fcl"

    def __init__(self, body1: CollisionBody, body2: CollisionBody):
        self._o1 = fcl.CollisionObject(body1.geometry, fcl.Transform())
        self._o2 = fcl.CollisionObject(body2.geometry, fcl.Transform())
        with warnings.catch_warnings():
            # python-fcl marks the flag deprecated; BVH queries return garbage points without it
            warnings.simplefilter("ignore", DeprecationWarning)
            self._request = fcl.DistanceRequest(
                enable_nearest_points=True, enable_signed_distance=True
            )

    def set_poses(self, H1: np.ndarray, H2: np.ndarray) -> None:  # noqa: D102
        self._o1.setRotation(H1[:3, :3])
        self._o1.setTranslation(H1[:3, 3])
        self._o2.setRotation(H2[:3, :3])
        self._o2.setTranslation(H2[:3, 3])

    def set_pose1(self, R1: np.ndarray, t1: np.ndarray) -> None:  # noqa: D102
        self._o1.setRotation(R1)
        self._o1.setTranslation(t1)

    def set_pose2(self, R2: np.ndarray, t2: np.ndarray) -> None:  # noqa: D102
        self._o2.setRotation(R2)
        self._o2.setTranslation(t2)

    def query(self) -> tuple[float, np.ndarray, np.ndarray]:  # noqa: D102
        result = fcl.DistanceResult()
        d = fcl.distance(self._o1, self._o2, self._request, result)
        p1, p2 = result.nearest_points
        return d, p1, p2
