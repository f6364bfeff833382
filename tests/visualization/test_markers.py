"""Constraint markers: drawn where the cycle's rows put each constraint, coloured by h."""

import numpy as np
import pytest

from controller_pkg.config import build_controller
from controller_pkg.robot_model import RobotModel
from controller_pkg.visualization import ConstraintMarkers, MarkerKind, h_colors
from controller_pkg.visualization.marker import FEASIBLE, VIOLATED
from controller_pkg.visualization.polygon_markers import edge_vertices

TARGET = [1.0, 0.0, 1.0]
HALF_ANGLE = 0.6
SQUARE = [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def _formulation(h_d):
    return {"type": "adaptive_gains", "h_d": h_d}


@pytest.fixture(scope="module")
def cycle(robot):
    """One controller step with a constraint of every drawn kind; its markers by namespace."""
    cfg = {
        "dt": 0.005,
        "tasks": {"posture": {"type": "posture", "kp": 10.0}},
        "estimator": {"imu_tilt_tolerance": 0.0},
        "constraints": {
            "elbows": {"type": "distance", "pairs": [["WAIST_R_S", "R_ELBOW_P_S"],
                                                     ["WAIST_R_S", "L_ELBOW_P_S"]],
                       "delta_min": [0.05, 0.05], "formulation": _formulation(0.04)},
            "polygon": {"type": "com_polygon", "vertices": SQUARE, "margin": 0.02,
                        "formulation": _formulation(0.01)},
            "view": {"type": "field_of_view", "frame": "dcamera", "target": TARGET,
                     "half_angle": HALF_ANGLE, "formulation": _formulation(0.1)},
            "box": {"type": "cartesian_box", "frame": "r_wrist", "axes": "xz",
                    "lower": [-0.5, 0.2], "upper": [0.8, 1.5], "formulation": _formulation(0.05)},
            # the elbow is nearer its upper limit, the knee its lower one; a wide margin
            # gives them distinct colours
            "arm": {"type": "joint_position", "joints": ["R_ELBOW_P", "R_KNEE"],
                    "formulation": _formulation(1.0)},
        },
    }
    ctl = build_controller(cfg, robot)
    q = robot.q_reference.copy()
    q[2] = 0.8
    result = ctl.step(0.0, q[7:], (q[3:7].copy(), np.zeros(3)))
    builder = ConstraintMarkers(robot, ctl.builder.constraints, ctl.builder.contacts)
    markers = builder.build(ctl.kin, result.constraints)
    by_ns = {}
    for m in markers:
        by_ns.setdefault(m.namespace, []).append(m)
    states = {s.name: s for s in result.constraints}
    geometries = {p.name: p.geometry for p in ctl.builder.constraints}
    return ctl, by_ns, states, geometries


def test_h_colours_violated_bound_margin_and_no_margin():
    c = h_colors(np.array([-0.01, 0.0, 0.02, 0.04, 0.1, 0.3, np.nan]),
                 np.array([0.04, 0.04, 0.04, 0.04, 0.04, np.nan, 0.04]))
    assert tuple(c[0]) == VIOLATED and tuple(c[6]) == VIOLATED
    assert c[1, :3].tolist() == [1.0, 0.0, 0.1]           # at the bound: red
    assert c[2, :3] == pytest.approx([0.5, 0.4, 0.1])     # half way to the margin
    assert c[3, :3].tolist() == c[4, :3].tolist() == [0.0, 0.8, 0.1]  # beyond: green
    assert c[5, :3].tolist() == [0.0, 0.8, 0.1]           # no margin, feasible: green
    assert FEASIBLE[:2] == (0.1, 0.8)


def test_every_kind_is_drawn(cycle):
    _, by_ns, _, _ = cycle
    assert {"elbows", "polygon", "view", "box", "arm", "com", "support_polygon"} <= set(by_ns)


def test_distance_segments_are_the_rows_witness_points(cycle):
    _, by_ns, states, geometries = cycle
    line = next(m for m in by_ns["elbows"] if m.kind == MarkerKind.LINE_LIST)
    dists = geometries["elbows"].last_distances
    expected = np.array([p for d in dists for p in (d.p1, d.p2)])
    np.testing.assert_array_equal(line.points, expected)
    lengths = np.linalg.norm(line.points[1::2] - line.points[0::2], axis=1)
    np.testing.assert_allclose(lengths, states["elbows"].value, atol=1e-9)
    np.testing.assert_array_equal(line.colors[0::2], h_colors(states["elbows"].h,
                                                              states["elbows"].h_d))


def test_polygon_edges_sit_at_the_bounds(cycle):
    ctl, by_ns, states, geometries = cycle
    (edges,) = by_ns["polygon"]
    corners = np.unique(np.round(edges.points[:, :2], 12), axis=0)
    # the square shrunk by the 0.02 m margin
    assert sorted(map(tuple, corners)) == sorted(
        (x, y) for x in (-0.08, 0.08) for y in (-0.08, 0.08))
    # each drawn edge is at its row's h from the CoM, along the row's normal
    com = ctl.kin.data.com[0][:2]
    starts = edges.points[0::2, :2]
    h = np.einsum("ij,ij->i", geometries["polygon"].normals, com - starts)
    np.testing.assert_allclose(h, states["polygon"].h, atol=1e-12)


def test_edge_vertices_follow_moved_bounds():
    normals = np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]])
    V = edge_vertices(normals, np.array([-0.1, -0.2, -0.3, -0.4]))
    for n, b, start, end in zip(normals, [-0.1, -0.2, -0.3, -0.4], V, np.roll(V, -1, axis=0),
                                strict=True):
        assert n @ start == pytest.approx(b) and n @ end == pytest.approx(b)


def test_view_cone_has_the_bound_as_half_angle(cycle, robot):
    ctl, by_ns, states, geometries = cycle
    cone = by_ns["view"][0]
    M = ctl.kin.data.oMf[robot.frame_id("dcamera")]
    apex, axis = M.translation, M.rotation @ geometries["view"].axis
    rays = cone.points[:2 * 16].reshape(-1, 2, 3)
    assert np.allclose(rays[:, 0], apex)
    d = rays[:, 1] - rays[:, 0]
    angles = np.arccos(d @ axis / np.linalg.norm(d, axis=1))
    np.testing.assert_allclose(angles, states["view"].bound[0], atol=1e-9)
    depth = np.linalg.norm(np.array(TARGET) - apex)
    np.testing.assert_allclose(d @ axis, depth, atol=1e-9)


def test_box_spans_its_bounds_on_the_bounded_axes(cycle, robot):
    ctl, by_ns, states, _ = cycle
    edges, point = by_ns["box"]
    p = ctl.kin.data.oMf[robot.frame_id("r_wrist")].translation
    lo, hi = edges.points.min(axis=0), edges.points.max(axis=0)
    assert (lo[0], lo[2], hi[0], hi[2]) == pytest.approx((-0.5, 0.2, 0.8, 1.5))
    assert (lo[1], hi[1]) == pytest.approx((p[1] - 0.5, p[1] + 0.5))  # y is not bounded
    np.testing.assert_allclose(point.points[0], p)
    assert states["box"].bound.tolist() == [-0.5, 0.2, 0.8, 1.5]


def test_joint_limit_spheres_at_the_joints_coloured_by_the_nearer_limit(cycle, robot):
    ctl, by_ns, states, _ = cycle
    (spheres,) = by_ns["arm"]
    for k, name in enumerate(["R_ELBOW_P", "R_KNEE"]):
        np.testing.assert_allclose(spheres.points[k],
                                   ctl.kin.data.oMi[robot.model.getJointId(name)].translation)
    h = states["arm"].h
    nearer = np.minimum(h[:2], h[2:])
    np.testing.assert_array_equal(spheres.colors, h_colors(nearer, states["arm"].h_d[:2]))


def test_com_and_support_polygon(cycle):
    ctl, by_ns, _, _ = cycle
    com = by_ns["com"][0]
    np.testing.assert_allclose(com.points[0], ctl.kin.data.com[0])
    (support,) = by_ns["support_polygon"]
    assert support.kind == MarkerKind.LINE_STRIP
    np.testing.assert_array_equal(support.points[0], support.points[-1])  # closed
    # the feet's 8 sole corners: the hull spans both feet (about 0.2 m apart in y)
    assert np.ptp(support.points[:, 1]) > 0.15
