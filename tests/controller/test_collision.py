"""Collision bodies: look-up, hull and mesh distances and witness points against coal/Pinocchio.

Every pair at random configurations: test_collision_vs_coal.py; the distance engines:
test_collision_engines.py.
"""

import coal
import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.collision import CollisionBodies, CollisionPair, collision_bodies
from controller_pkg.errors import ConstraintDefinitionError, NameNotFound
from controller_pkg.robot_model import RobotModel

PAIRS = [("WAIST_R_S_0", "R_ELBOW_P_S_0"), ("WAIST_R_S_0", "L_ELBOW_P_S_0"),
         ("PELVIS_S_0", "R_WRIST_Y_S_0")]


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def _arms_in(robot):
    """Half-sitting with the arms swung towards the torso (elbows a few cm from the waist)."""
    return robot.configuration({
        "R_SHOULDER_P": -0.3, "R_SHOULDER_R": 0.15, "R_ELBOW_P": -1.2,
        "L_SHOULDER_P": -0.2, "L_SHOULDER_R": -0.1, "L_ELBOW_P": -1.0, "WAIST_Y": 0.2,
    }, base_position=(0.05, -0.1, 0.8), base_quaternion_xyzw=(0.0, 0.0, 0.0998, 0.995))


def _placed(robot, q):
    data = robot.model.createData()
    gdata = pin.GeometryData(robot.collision_model)
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata, q)
    return data, gdata


def test_lookup_by_geometry_and_link_name(robot):
    bodies = CollisionBodies(robot)
    by_geom = bodies.body("WAIST_R_S_0")
    by_link = bodies.body("WAIST_R_S")
    assert by_geom.link == by_link.link == "WAIST_R_S"
    assert by_geom.joint_id == by_link.joint_id == robot.model.getJointId("WAIST_R")
    assert by_geom.shape == "convex" and by_geom.vertices.shape[1] == 3
    assert bodies.body("WAIST_R_S_0") is by_geom  # cached
    assert collision_bodies(robot) is collision_bodies(robot)


def test_unknown_name_lists_available_names(robot):
    bodies = CollisionBodies(robot)
    with pytest.raises(NameNotFound) as err:
        bodies.body("WAIST")
    assert "WAIST_R_S" in err.value.available and "R_ELBOW_P_S_0" in err.value.available
    assert "R_ELBOW_P_S" in str(err.value)
    with pytest.raises(ConstraintDefinitionError, match="shape"):
        CollisionBodies(robot, shape="sphere")


def test_same_joint_pair_is_refused(robot):
    bodies = CollisionBodies(robot)
    with pytest.raises(ConstraintDefinitionError, match="same joint"):
        CollisionPair(bodies.body("R_WRIST_Y_S_0"), bodies.body("R_WRIST_Y_S"))


@pytest.mark.parametrize("pair", PAIRS)
def test_convex_distance_matches_coal(robot, pair):
    """The pair's hull distance and witness points equal coal's on hulls built by Pinocchio."""
    q = _arms_in(robot)
    data, gdata = _placed(robot, q)
    bodies = CollisionBodies(robot, "convex")
    result = CollisionPair(bodies.body(pair[0]), bodies.body(pair[1])).distance(data)
    cm = robot.collision_model
    hulls, poses = [], []
    for name in pair:
        gid = cm.getGeometryId(name)
        geom = cm.geometryObjects[gid].geometry.clone()
        geom.buildConvexHull(True, "Qt")
        hulls.append(geom.convex)
        M = gdata.oMg[gid]
        poses.append(coal.Transform3s(M.rotation, M.translation))
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    d = coal.distance(hulls[0], poses[0], hulls[1], poses[1], req, res)
    assert d > 0.005
    assert result.distance == pytest.approx(d, abs=1e-6)
    np.testing.assert_allclose(result.p1, res.getNearestPoint1(), atol=1e-5)
    np.testing.assert_allclose(result.p2, res.getNearestPoint2(), atol=1e-5)
    np.testing.assert_allclose(result.normal, (result.p2 - result.p1) / d, atol=1e-6)


@pytest.mark.parametrize("pair", PAIRS[:2])
def test_bvh_distance_matches_pinocchio_and_bounds_hull(robot, pair):
    """The BVH mesh distance (python-fcl) equals pin.computeDistance; hulls underestimate."""
    q = _arms_in(robot)
    data, gdata = _placed(robot, q)
    cm = robot.collision_model.copy()
    ids = [cm.getGeometryId(n) for n in pair]
    cm.addCollisionPair(pin.CollisionPair(*ids))
    gdata = pin.GeometryData(cm)
    pin.updateGeometryPlacements(robot.model, data, cm, gdata, q)
    pin_res = pin.computeDistance(cm, gdata, 0)
    mesh = CollisionBodies(robot, "bvh")
    bvh = CollisionPair(mesh.body(pair[0]), mesh.body(pair[1])).distance(data)
    hull = CollisionPair(*(collision_bodies(robot).body(n) for n in pair)).distance(data)
    assert bvh.distance == pytest.approx(pin_res.min_distance, abs=1e-6)
    assert np.linalg.norm(bvh.p2 - bvh.p1) == pytest.approx(bvh.distance, abs=1e-6)
    assert hull.distance <= bvh.distance + 1e-9
    assert bvh.distance - hull.distance < 0.03  # TOOLCHAIN.md: hulls lose up to 17 mm


def test_penetration_gives_negative_distance_and_consistent_normal(robot):
    """Overlapping hulls: signed distance < 0 and n^T (p2 - p1) = distance, as when apart."""
    bodies = CollisionBodies(robot)
    pair = CollisionPair(bodies.body("WAIST_R_S"), bodies.body("R_ELBOW_P_S"))
    data, _ = _placed(robot, robot.q_reference)
    apart = pair.distance(data)
    j1, j2 = pair.body1.joint_id, pair.body2.joint_id
    data.oMi[j2] = data.oMi[j1] * pin.SE3(np.eye(3), np.array([0.0, -0.12, 0.2]))
    inside = pair.distance(data)
    assert apart.distance > 0.05 and inside.distance < -0.005
    for res in (apart, inside):
        assert np.linalg.norm(res.normal) == pytest.approx(1.0)
        assert res.normal @ (res.p2 - res.p1) == pytest.approx(res.distance, abs=1e-6)
