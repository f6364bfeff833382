r"""coal as a distance engine: GJK stopped on its duality gap, EPA when penetrating.

GJK stops when the gap between the simplex's distance to the origin and the lower bound given
by the last support point is below ``gjk_tolerance`` (coal's ``DualityGap`` criterion,
``Absolute``): a bound on the distance's error, unlike python-fcl's tests. Why 1e-12 m and
not coal's default (relative, 1e-6): the witness points matter as much as the distance. The
separation vector p2 - p1 of a stopped GJK is off by up to :math:`\sqrt{2 d\, \epsilon}`, and
the ``"witness"`` drift differentiates the normal over a 1 um step. Against an exact
feature-pair enumeration on 3046 separated samples of all JVRC-1 pairs, the normal was off by
up to 5.1e-6 with 1e-9 m and 9.1e-12 with 1e-12 m (4.5e-5 with coal's default, on 889
samples of the controller's pairs), at no measurable cost (1.1-2.0 us a query either way).
Within 0.1 mm of contact the gap of the answer, checked independently (a separating plane
normal to p2 - p1 over the hull vertices), reached 6.2e-7 m.

EPA keeps coal's default 1e-6 m: penetration depths within 1e-6 m of python-fcl's (libccd,
an independent EPA) on all 2.5e6 penetrating samples of the bench. Tighter, it silently
returns too deep a face now and then (at 1e-9 m: -0.075 m for -0.057 m on
R_SHOULDER_P_S/R_SHOULDER_Y_S, -0.122 m for -0.029 m on L_ELBOW_Y_S/L_WRIST_Y_S).

Too small a tolerance is not reachable in double precision: coal then returns -DBL_MAX (NaN
points), or 0 with coincident points for bodies apart (GJK at 1e-13 m: 1.3e-5 of the JVRC-1
queries; at 1e-12 m: 2 in 5.5e7). Such an answer is queried again with the FALLBACK
tolerances and counted in ``fallbacks``.

A result object is reused, and must be cleared before each query: coal updates a used
result's distance but not always its nearest points.
"""

import coal
import numpy as np

from controller_pkg.collision.collision_body import CollisionBody
from controller_pkg.collision.distance_query import DistanceQuery

#: GJK duality-gap tolerance in [m] (absolute).
GJK_TOLERANCE = 1e-12

#: GJK and EPA tolerances in [m] of the second query when the first one failed.
FALLBACK_GJK_TOLERANCE, FALLBACK_EPA_TOLERANCE = 1e-6, 1e-5

#: EPA tolerance (penetration depth) in [m].
EPA_TOLERANCE = 1e-6


def distance_request(
    gjk_tolerance: float = GJK_TOLERANCE, epa_tolerance: float = EPA_TOLERANCE,
    gjk_max_iterations: int = 128, epa_max_iterations: int = 64,
) -> coal.DistanceRequest:
    """A signed-distance request stopped on the absolute duality gap (see the module)."""
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    request.gjk_convergence_criterion = coal.GJKConvergenceCriterion.DualityGap
    request.gjk_convergence_criterion_type = coal.GJKConvergenceCriterionType.Absolute
    request.gjk_tolerance = gjk_tolerance
    request.epa_tolerance = epa_tolerance
    request.gjk_max_iterations = gjk_max_iterations
    request.epa_max_iterations = epa_max_iterations
    return request


class CoalDistance(DistanceQuery):
    """coal distance of two bodies' ``coal_geometry``, signed, with nearest points.

    Args:
        body1: first body.
        body2: second body.

    Attributes:
        fallbacks: number of queries answered with the FALLBACK tolerances (see the module).
    """

    engine = "coal"

    def __init__(self, body1: CollisionBody, body2: CollisionBody):
        self._g1, self._g2 = body1.coal_geometry, body2.coal_geometry
        self._T1, self._T2 = coal.Transform3s(), coal.Transform3s()
        self._request = distance_request()
        self._fallback = distance_request(FALLBACK_GJK_TOLERANCE, FALLBACK_EPA_TOLERANCE)
        self._result = coal.DistanceResult()
        self.fallbacks = 0

    def set_poses(self, H1: np.ndarray, H2: np.ndarray) -> None:  # noqa: D102
        self._T1.setRotation(H1[:3, :3])
        self._T1.setTranslation(H1[:3, 3])
        self._T2.setRotation(H2[:3, :3])
        self._T2.setTranslation(H2[:3, 3])

    def set_pose1(self, R1: np.ndarray, t1: np.ndarray) -> None:  # noqa: D102
        self._T1.setRotation(R1)
        self._T1.setTranslation(t1)

    def set_pose2(self, R2: np.ndarray, t2: np.ndarray) -> None:  # noqa: D102
        self._T2.setRotation(R2)
        self._T2.setTranslation(t2)

    def query(self) -> tuple[float, np.ndarray, np.ndarray]:  # noqa: D102
        res = self._result
        # coal updates a used result's distance but not always its nearest points
        res.clear()
        d = coal.distance(self._g1, self._T1, self._g2, self._T2, self._request, res)
        if not -1e300 < d < 1e300 or d == 0.0:  # NaN, -DBL_MAX or 0: coal failed (module)
            self.fallbacks += 1
            res.clear()
            d = coal.distance(self._g1, self._T1, self._g2, self._T2, self._fallback, res)
        return d, res.getNearestPoint1(), res.getNearestPoint2()
