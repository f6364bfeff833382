"""Distance engines: which one a pair uses, python-fcl's early GJK stop, coal's result reuse."""

import coal
import fcl
import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.collision import (
    CoalDistance,
    CollisionBodies,
    CollisionBody,
    CollisionPair,
    convex_hull,
    fcl_convex,
    preferred_engine,
)
from controller_pkg.collision.coal_distance import distance_request
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.robot_model import RobotModel

# two tetrahedra with crossed edges 3 m apart: the closest points are (0, 0, 0) and (0, 3, 0)
TETRA_A = [(1, 0, 1), (-1, 0, -1), (1, -1, -1), (-1, -1, 1)]
TETRA_B = [(-1, 3, 1), (1, 3, -1), (1, 4, 1), (-1, 4, -1)]


class _Placements:
    """The part of a pin.Data a pair reads: joint placements (identity: bodies in world)."""

    def __init__(self, n: int = 3):
        self.oMi = [pin.SE3.Identity() for _ in range(n)]


def _tetrahedron(name: str, joint_id: int, vertices) -> CollisionBody:
    # fcl's linear support scan keeps the first vertex of a tie: keep the order given
    vertices = np.asarray(vertices, dtype=float)
    faces = np.array([(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)])
    return CollisionBody(name, name, joint_id, pin.SE3.Identity(), fcl_convex(vertices, faces),
                         "convex", vertices, convex_hull(vertices)[2])


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


@pytest.fixture(scope="module")
def tetrahedra():
    return _tetrahedron("A", 1, TETRA_A), _tetrahedron("B", 2, TETRA_B)


def _fcl_distance(body1, body2, **request):
    req = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=True,
                              **request)
    res = fcl.DistanceResult()
    d = fcl.distance(fcl.CollisionObject(body1.geometry), fcl.CollisionObject(body2.geometry),
                     req, res)
    return d, res.nearest_points


def test_python_fcl_stops_gjk_at_a_support_point_of_equal_norm(tetrahedra):
    """The upstream defect (collision/fcl_distance.py, 1.): sqrt(13) for 3, at two vertices.

    If this fails, python-fcl changed: revisit preferred_engine and these notes.
    """
    d, (p1, p2) = _fcl_distance(*tetrahedra)
    assert d == pytest.approx(np.sqrt(13.0), abs=1e-9)
    np.testing.assert_allclose(p1, [1, 0, 1], atol=1e-12)
    np.testing.assert_allclose(p2, [-1, 3, 1], atol=1e-12)
    # no request setting changes it: python-fcl passes gjk_solver_type as rel_err
    d_indep, _ = _fcl_distance(*tetrahedra, gjk_solver_type=fcl.GJKSolverType.GST_INDEP)
    assert d_indep == d


def test_hull_pair_distance_is_exact_on_the_crossed_tetrahedra(tetrahedra):
    pair = CollisionPair(*tetrahedra)
    assert pair.engine == "coal"
    res = pair.distance(_Placements())
    assert res.distance == pytest.approx(3.0, abs=1e-12)
    np.testing.assert_allclose(res.p1, [0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(res.p2, [0, 3, 0], atol=1e-9)
    np.testing.assert_allclose(res.normal, [0, 1, 0], atol=1e-9)
    assert CollisionPair(*tetrahedra, engine="fcl").distance(_Placements()).distance > 3.6


def test_mirrored_shoulders_at_the_reference_posture(robot):
    """JVRC-1's case: fcl +4.5 mm on L/R_SHOULDER_P_S; the pair's distance is the exact one."""
    bodies = CollisionBodies(robot)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.q_reference)
    names = ("L_SHOULDER_P_S", "R_SHOULDER_P_S")
    pair = bodies.pair(*names)
    before = CollisionPair(pair.body1, pair.body2, engine="fcl").distance(data).distance
    res = pair.distance(data)
    # exact: the hulls are mirror images across y = 0, their closest faces parallel to it
    exact = 0.2781752976742
    assert res.distance == pytest.approx(exact, abs=1e-9)
    assert before - exact > 4e-3
    assert res.normal @ (res.p2 - res.p1) == pytest.approx(res.distance, abs=1e-12)


def test_engine_choice(robot):
    hulls, meshes = CollisionBodies(robot, "convex"), CollisionBodies(robot, "bvh")
    assert hulls.pair("WAIST_R_S", "R_ELBOW_P_S").engine == "coal"
    assert meshes.pair("WAIST_R_S", "R_ELBOW_P_S").engine == "fcl"
    assert preferred_engine("primitive", "primitive") == "coal"
    assert preferred_engine("bvh", "primitive") == "coal"
    body1, body2 = hulls.body("WAIST_R_S"), hulls.body("R_ELBOW_P_S")
    assert CollisionPair(body1, body2, engine="fcl").engine == "fcl"
    with pytest.raises(ConstraintDefinitionError, match="engine"):
        CollisionPair(body1, body2, engine="bullet")


def test_bvh_pairs_keep_python_fcl_and_agree_with_coal(robot):
    """Where python-fcl is right (BVH triangle distances) it stays, and coal agrees with it."""
    meshes = CollisionBodies(robot, "bvh")
    rng = np.random.default_rng(3)
    data = robot.model.createData()
    for _ in range(5):
        q = robot.q_reference.copy()
        q[7:] = rng.uniform(robot.limits.q_min, robot.limits.q_max)
        pin.forwardKinematics(robot.model, data, q)
        for names in (("WAIST_R_S", "R_ELBOW_P_S"), ("PELVIS_S", "L_WRIST_Y_S")):
            pair = meshes.pair(*names)
            ref = CollisionPair(pair.body1, pair.body2, engine="coal").distance(data)
            res = pair.distance(data)
            if ref.distance > 1e-3:
                assert res.distance == pytest.approx(ref.distance, abs=1e-9)
                np.testing.assert_allclose(res.p2 - res.p1, ref.p2 - ref.p1, atol=1e-8)


def test_sphere_box_pairs_are_exact():
    """Primitives go to coal too: python-fcl's GJK stops early on them as well (2. in notes)."""
    rng = np.random.default_rng(0)
    sphere = CollisionBody("s", "s", 1, pin.SE3.Identity(), fcl.Sphere(0.1), "primitive",
                           np.zeros((0, 3)), coal.Sphere(0.1))
    half = np.array([0.05, 0.1, 0.15])
    box = CollisionBody("b", "b", 2, pin.SE3.Identity(), fcl.Box(*(2 * half)), "primitive",
                        np.zeros((0, 3)), coal.Box(*(2 * half)))
    pair, before = CollisionPair(sphere, box), CollisionPair(sphere, box, engine="fcl")
    data = _Placements()
    errors, errors_fcl = [], []
    for _ in range(300):
        data.oMi[1] = pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform(-0.4, 0.4, 3))
        data.oMi[2] = pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform(-0.4, 0.4, 3))
        c = data.oMi[2].actInv(data.oMi[1].translation)
        exact = np.linalg.norm(c - np.clip(c, -half, half)) - 0.1
        if exact > 1e-3:
            errors.append(abs(pair.distance(data).distance - exact))
            errors_fcl.append(abs(before.distance(data).distance - exact))
    assert len(errors) > 100 and max(errors) < 1e-9
    assert max(errors_fcl) > 1e-6


def test_a_reused_coal_result_reports_the_new_witness_points(robot):
    """coal.distance updates a used result's distance but not always its nearest points."""
    bodies = CollisionBodies(robot)
    pair = bodies.pair("WAIST_R_S", "R_ELBOW_P_S")
    fresh = CollisionPair(pair.body1, pair.body2)
    rng = np.random.default_rng(1)
    data = robot.model.createData()
    worst = 0.0
    for _ in range(40):
        q = robot.q_reference.copy()
        q[7:] = rng.uniform(robot.limits.q_min, robot.limits.q_max)
        pin.forwardKinematics(robot.model, data, q)
        res = pair.distance(data)  # the pair's engine holds the result of the previous state
        ref = CollisionPair(fresh.body1, fresh.body2).distance(data)
        worst = max(worst, np.abs(res.p1 - ref.p1).max(), np.abs(res.p2 - ref.p2).max())
    assert worst < 1e-12


def _pinocchio_poses(robot, seed, config, names):
    """World poses of two geometries placed by Pinocchio at a bench configuration."""
    q = robot.q_reference.copy()
    q[7:] = np.random.default_rng((seed, config)).uniform(robot.limits.q_min,
                                                          robot.limits.q_max)
    cm = robot.collision_model
    data, gdata = robot.model.createData(), pin.GeometryData(cm)
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, cm, gdata)
    return [gdata.oMg[cm.getGeometryId(n)].homogeneous for n in names]


@pytest.mark.parametrize(("config", "names", "tolerances", "exact"), [
    # GJK at 1e-13 m, which it cannot reach there (exact: QP on the hull vertices)
    (98726, ("L_HIP_Y_S_0", "L_UTHUMB_S_0"), (1e-13, 1e-6), 1.0648458821407),
    # EPA at 1e-9 m (exact: separating-axis depth)
    (22112, ("L_ELBOW_Y_S_0", "L_WRIST_Y_S_0"), (1e-12, 1e-9), -0.029611046023973),
])
def test_a_failed_query_is_answered_with_the_fallback_tolerances(
        robot, config, names, tolerances, exact):
    """coal returns -DBL_MAX when it cannot meet its tolerance; the engine asks again.

    Samples of tests/bench/bench_fcl_vs_coal.py (seed 0) where coal fails with tolerances
    tighter than the engine's, placed by Pinocchio as there (which samples fail depends on the
    last bits of the poses).
    """
    bodies = CollisionBodies(robot)
    query = CoalDistance(bodies.body(names[0]), bodies.body(names[1]))
    query._request = distance_request(*tolerances)
    query.set_poses(*_pinocchio_poses(robot, 0, config, names))
    res = coal.DistanceResult()
    raw = coal.distance(query._g1, query._T1, query._g2, query._T2, query._request, res)
    assert raw < -1e300  # coal's failure (if coal changed, find another sample)
    d, p1, p2 = query.query()
    assert d == pytest.approx(exact, abs=1e-6)
    assert np.linalg.norm(p2 - p1) == pytest.approx(abs(d), abs=1e-8)
    assert query.fallbacks == 1


@pytest.mark.parametrize(("config", "names", "exact"), [
    (27518, ("L_ELBOW_Y_S_0", "L_WRIST_Y_S_0"), -0.029465062894774),
    (3249, ("R_SHOULDER_P_S_0", "R_SHOULDER_Y_S_0"), -0.057399454),
])
def test_epa_keeps_its_default_tolerance(robot, config, names, exact):
    """At 1e-9 m coal's EPA returns too deep a face here; at 1e-6 m (the engine's) it does not.

    Samples of tests/bench/bench_fcl_vs_coal.py (seed 0); exact: separating-axis depth.
    """
    bodies = CollisionBodies(robot)
    query = CoalDistance(bodies.body(names[0]), bodies.body(names[1]))
    query.set_poses(*_pinocchio_poses(robot, 0, config, names))
    assert query.query()[0] == pytest.approx(exact, abs=1e-6)
    res = coal.DistanceResult()
    tight = coal.distance(query._g1, query._T1, query._g2, query._T2,
                          distance_request(epa_tolerance=1e-9), res)
    assert tight < exact - 1e-2  # coal's silent failure (if coal changed, revisit EPA_TOLERANCE)
