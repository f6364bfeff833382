r"""Collision bodies for python-fcl, built from the robot's URDF collision geometry.

A body is the collision geometry of one Pinocchio geometry object (``WAIST_R_S_0``) or of a whole
link (``WAIST_R_S``: every geometry object attached to the link, merged). Meshes become convex
hulls (``fcl.Convex``, about 4 us a distance query, underestimates the mesh distance) built with
coal's ``buildConvexHull(True, "Qt")``, or BVH meshes (``fcl.BVHModel``, exact but about 40x
slower). Primitive shapes (box, sphere, cylinder, capsule) map onto their fcl counterparts.

The pair kinematics below model the distance as the distance between the two witness points,
each held fixed in its body during the cycle (the model of mc_rtc's collision constraint):

.. math:: \delta = n^T (p_2 - p_1), \quad \dot\delta = n^T (\dot p_2 - \dot p_1),

.. math::
    \ddot\delta = n^T (\ddot p_2 - \ddot p_1)
    + \frac{\|(I - n n^T)(\dot p_2 - \dot p_1)\|^2}{\delta}

The Jacobian (first line) is exact for any pair of convex bodies (the witness points' sliding
is orthogonal to n); the last term of the drift is exact for vertex-vertex closest features and
an approximation otherwise (it is second order in the relative tangential velocity).
"""

import warnings
import weakref
from dataclasses import dataclass

import coal
import fcl
import numpy as np
import pinocchio as pin

from controller_pkg.errors import ConstraintDefinitionError, NameNotFound
from controller_pkg.robot_model import RobotModel

#: Shapes a mesh can be turned into.
SHAPES = ("convex", "bvh")

#: Smallest |delta| in [m] used as the denominator of the tangential drift term.
DELTA_FLOOR = 1e-3


@dataclass(frozen=True)
class CollisionBody:
    """One rigid collision body attached to a joint of the model.

    Attributes:
        name: the name it was looked up by (geometry or link name).
        link: name of the link (Pinocchio body frame) it belongs to.
        joint_id: Pinocchio id of the joint that carries it.
        placement: pose of the geometry in the joint frame.
        geometry: the python-fcl geometry (``fcl.Convex``, ``fcl.BVHModel`` or a primitive).
        shape: "convex", "bvh" or "primitive".
        vertices: mesh or hull vertices in the geometry frame in [m], shape (k, 3) (empty for
            primitives).
    """

    name: str
    link: str
    joint_id: int
    placement: pin.SE3
    geometry: fcl.CollisionGeometry
    shape: str
    vertices: np.ndarray


@dataclass(frozen=True)
class PairDistance:
    """Result of one distance query.

    Attributes:
        distance: signed distance in [m] (negative when penetrating).
        p1: witness point on body 1 in the world frame, shape (3,).
        p2: witness point on body 2 in the world frame, shape (3,).
        normal: unit vector from body 1 to body 2, shape (3,).
    """

    distance: float
    p1: np.ndarray
    p2: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True)
class PairKinematics:
    """Distance of two body-fixed points and its derivatives (see the module's equation).

    Attributes:
        delta: signed distance in [m].
        normal: unit vector from point 1 to point 2 (flipped when delta < 0), shape (3,).
        rate: delta-dot in [m/s].
        J: Jacobian of delta-dot w.r.t. v, shape (nv,).
        drift: delta-ddot at vdot = 0 in [m/s^2].
    """

    delta: float
    normal: np.ndarray
    rate: float
    J: np.ndarray
    drift: float


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (``np.cross`` costs about 40 us on such small inputs)."""
    return np.array([
        a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]
    ])


def _hull(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hull of a point cloud with coal (qhull "Qt"): (points (k, 3), triangles (f, 3))."""
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(0, len(vertices))
    bvh.addVertices(np.ascontiguousarray(vertices, dtype=float))
    bvh.endModel()
    bvh.buildConvexHull(True, "Qt")
    hull = bvh.convex
    points = np.array(hull.points(), dtype=float)
    tris = np.array(
        [[hull.polygons(i)[k] for k in range(3)] for i in range(hull.num_polygons)], dtype=int
    )
    return points, tris


def fcl_convex(points: np.ndarray, triangles: np.ndarray) -> fcl.Convex:
    """An ``fcl.Convex`` from hull points (k, 3) and triangles (f, 3)."""
    faces = np.hstack([np.full((len(triangles), 1), 3), triangles]).ravel()
    return fcl.Convex(np.ascontiguousarray(points), len(triangles), faces)


def fcl_bvh(vertices: np.ndarray, triangles: np.ndarray) -> fcl.BVHModel:
    """An ``fcl.BVHModel`` mesh from vertices (k, 3) and triangles (f, 3)."""
    bvh = fcl.BVHModel()
    bvh.beginModel(len(vertices), len(triangles))
    bvh.addSubModel(np.ascontiguousarray(vertices), np.ascontiguousarray(triangles))
    bvh.endModel()
    return bvh


def _mesh_arrays(geom) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (k, 3) and triangles (f, 3) of a coal BVH or Convex geometry."""
    if isinstance(geom, coal.BVHModelBase):
        verts = np.array(geom.vertices(), dtype=float)
        tris = np.array(
            [[geom.tri_indices(i)[k] for k in range(3)] for i in range(geom.num_tris)], dtype=int
        )
        return verts, tris
    verts = np.array(geom.points(), dtype=float)
    tris = np.array(
        [[geom.polygons(i)[k] for k in range(3)] for i in range(geom.num_polygons)], dtype=int
    )
    return verts, tris


def _primitive(geom):
    """The fcl counterpart of a coal primitive, or None."""
    if isinstance(geom, coal.Box):
        return fcl.Box(*(2.0 * np.asarray(geom.halfSide)))
    if isinstance(geom, coal.Sphere):
        return fcl.Sphere(geom.radius)
    if isinstance(geom, coal.Cylinder):
        return fcl.Cylinder(geom.radius, 2.0 * geom.halfLength)
    if isinstance(geom, coal.Capsule):
        return fcl.Capsule(geom.radius, 2.0 * geom.halfLength)
    return None


class CollisionBodies:
    """Collision bodies of a robot, built on first use and cached, looked up by name.

    Args:
        robot: the robot model (its ``collision_model`` is read, never modified).
        shape: "convex" (hulls, default) or "bvh" (meshes) for mesh geometries.
    """

    def __init__(self, robot: RobotModel, shape: str = "convex"):
        if shape not in SHAPES:
            raise ConstraintDefinitionError("shape", f"'{shape}' not in {list(SHAPES)}")
        self.robot = robot
        self.shape = shape
        model, cm = robot.model, robot.collision_model
        self._by_geometry = {g.name: i for i, g in enumerate(cm.geometryObjects)}
        self._by_link: dict[str, list[int]] = {}
        for i, g in enumerate(cm.geometryObjects):
            self._by_link.setdefault(model.frames[g.parentFrame].name, []).append(i)
        self._cache: dict[str, CollisionBody] = {}

    def names(self) -> list[str]:
        """Every name :meth:`body` accepts: geometry names and link names, sorted."""
        return sorted(set(self._by_geometry) | set(self._by_link))

    def body(self, name: str) -> CollisionBody:
        """The body of a geometry object or of a link (all its geometry objects, merged).

        Raises:
            NameNotFound: no geometry or link of that name; the message lists the names.
        """
        if name in self._cache:
            return self._cache[name]
        if name in self._by_geometry:
            ids = [self._by_geometry[name]]
        elif name in self._by_link:
            ids = self._by_link[name]
        else:
            raise NameNotFound("collision body", name, self.names())
        body = self._build(name, ids)
        self._cache[name] = body
        return body

    def _build(self, name: str, ids: list[int]) -> CollisionBody:
        model, cm = self.robot.model, self.robot.collision_model
        objs = [cm.geometryObjects[i] for i in ids]
        joint_id = int(objs[0].parentJoint)
        link = model.frames[objs[0].parentFrame].name
        if len(objs) == 1:
            prim = _primitive(objs[0].geometry)
            if prim is not None:
                return CollisionBody(name, link, joint_id, objs[0].placement.copy(), prim,
                                     "primitive", np.zeros((0, 3)))
        verts, tris, offset = [], [], 0
        for g in objs:
            if _primitive(g.geometry) is not None:
                raise ConstraintDefinitionError(
                    name, "a link made of several geometries must be made of meshes only"
                )
            v, t = _mesh_arrays(g.geometry)
            # several geometries of a link are merged in the joint frame
            placement = g.placement if len(objs) > 1 else pin.SE3.Identity()
            verts.append(v @ placement.rotation.T + placement.translation)
            tris.append(t + offset)
            offset += len(v)
        verts, tris = np.vstack(verts), np.vstack(tris)
        placement = objs[0].placement.copy() if len(objs) == 1 else pin.SE3.Identity()
        if self.shape == "convex":
            points, hull_tris = _hull(verts)
            geometry = fcl_convex(points, hull_tris)
            verts = points
        else:
            geometry = fcl_bvh(verts, tris)
        return CollisionBody(name, link, joint_id, placement, geometry, self.shape, verts)


_BODIES: "weakref.WeakKeyDictionary[RobotModel, dict[str, CollisionBodies]]" = (
    weakref.WeakKeyDictionary()
)


def collision_bodies(robot: RobotModel, shape: str = "convex") -> CollisionBodies:
    """The shared :class:`CollisionBodies` of ``robot`` for ``shape`` (hulls built once)."""
    per_robot = _BODIES.setdefault(robot, {})
    if shape not in per_robot:
        per_robot[shape] = CollisionBodies(robot, shape)
    return per_robot[shape]


class CollisionPair:
    """Two collision bodies and their fcl objects, queried for distance each cycle.

    Args:
        body1: first body.
        body2: second body (the normal points from body 1 to body 2).
    """

    def __init__(self, body1: CollisionBody, body2: CollisionBody):
        if body1.joint_id == body2.joint_id:
            raise ConstraintDefinitionError(
                f"{body1.name}/{body2.name}", "both bodies move with the same joint"
            )
        self.body1, self.body2 = body1, body2
        self._o1 = fcl.CollisionObject(body1.geometry, fcl.Transform())
        self._o2 = fcl.CollisionObject(body2.geometry, fcl.Transform())
        with warnings.catch_warnings():
            # python-fcl marks the flag deprecated; BVH queries return garbage points without it
            warnings.simplefilter("ignore", DeprecationWarning)
            self._request = fcl.DistanceRequest(
                enable_nearest_points=True, enable_signed_distance=True
            )
        self._last_normal = np.array([0.0, 0.0, 1.0])

    def distance(self, data: pin.Data) -> PairDistance:
        """Signed distance and witness points at the placements held by ``data.oMi``."""
        for obj, body in ((self._o1, self.body1), (self._o2, self.body2)):
            M = data.oMi[body.joint_id] * body.placement
            obj.setTransform(fcl.Transform(M.rotation, M.translation))
        result = fcl.DistanceResult()
        d = fcl.distance(self._o1, self._o2, self._request, result)
        p1, p2 = (np.asarray(p, dtype=float) for p in result.nearest_points)
        diff = p2 - p1
        norm = np.linalg.norm(diff)
        if norm > 1e-9:
            normal = diff / norm if d >= 0.0 else -diff / norm
            self._last_normal = normal
        else:  # touching: the witness points coincide, keep the last direction
            normal = self._last_normal
        return PairDistance(float(d), p1, p2, normal)


def point_pair_kinematics(
    model: pin.Model, data: pin.Data, point1: tuple[int, np.ndarray],
    point2: tuple[int, np.ndarray], *, normal: np.ndarray | None = None,
) -> PairKinematics:
    r"""Signed distance between two body-fixed points along ``normal``, with its derivatives.

    ``data`` must hold joint placements, velocities, accelerations at vdot = 0 (``data.a``) and
    joint Jacobians (see :func:`controller_pkg.kinematics.update_kinematics`).

    .. math:: \delta = n^T (p_2 - p_1), \quad
        \ddot\delta = J \dot v + n^T (a_2 - a_1) + \|(I - n n^T)(\dot p_2 - \dot p_1)\|^2 / \delta

    Args:
        model: Pinocchio model.
        data: Pinocchio data at the current state.
        point1: (joint id, position in that joint's frame in [m], shape (3,)) of point 1.
        point2: the same for point 2.
        normal: unit direction, +-(p2 - p1)/|p2 - p1| (the sign gives delta's sign); by default
            (p2 - p1)/|p2 - p1|, so delta >= 0.

    Returns:
        PairKinematics (J of shape (nv,)).
    """
    p, v, a, J = [], [], [], []
    for joint, r in (point1, point2):
        M = data.oMi[joint]
        R = M.rotation
        arm = R @ r
        vel, acc = data.v[joint], data.a[joint]
        w = R @ vel.angular
        v_o = R @ vel.linear
        # classical acceleration of the joint origin, then of the body-fixed point
        a_o = R @ acc.linear + cross(w, v_o)
        alpha = R @ acc.angular
        p.append(M.translation + arm)
        v.append(v_o + cross(w, arm))
        a.append(a_o + cross(alpha, arm) + cross(w, cross(w, arm)))
        Jj = pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
        J.append(Jj[:3] - pin.skew(arm) @ Jj[3:])
    diff = p[1] - p[0]
    if normal is None:
        norm = np.linalg.norm(diff)
        normal = diff / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
    delta = float(normal @ diff)
    vrel, arel = v[1] - v[0], a[1] - a[0]
    rate = float(normal @ vrel)
    tangential = vrel - normal * rate
    denom = max(abs(delta), DELTA_FLOOR) * (1.0 if delta >= 0.0 else -1.0)
    drift = float(normal @ arel + tangential @ tangential / denom)
    return PairKinematics(delta, normal, rate, normal @ (J[1] - J[0]), drift)


def pair_kinematics(
    model: pin.Model, data: pin.Data, pair: CollisionPair
) -> tuple[PairKinematics, PairDistance]:
    """Distance query of ``pair``, then the witness-point kinematics of the module's equation.

    Returns:
        (PairKinematics, whose delta is fcl's signed distance up to rounding, the PairDistance).
    """
    dist = pair.distance(data)
    r1 = data.oMi[pair.body1.joint_id].actInv(dist.p1)
    r2 = data.oMi[pair.body2.joint_id].actInv(dist.p2)
    kin = point_pair_kinematics(
        model, data, (pair.body1.joint_id, r1), (pair.body2.joint_id, r2), normal=dist.normal
    )
    return kin, dist


#: Ways of computing the distance drift: the witness-point model or a numeric derivative.
DRIFT_MODELS = ("witness", "numeric")


def pair_rate(model: pin.Model, scratch: pin.Data, pair: CollisionPair, q, v) -> float:
    """delta-dot at (q, v), from scratch: forward kinematics into ``scratch`` and an fcl query."""
    pin.forwardKinematics(model, scratch, q, v)
    dist = pair.distance(scratch)
    vel = []
    for body, pw in ((pair.body1, dist.p1), (pair.body2, dist.p2)):
        M = scratch.oMi[body.joint_id]
        tw = scratch.v[body.joint_id]
        vel.append(M.rotation @ (tw.linear + cross(tw.angular, M.actInv(pw))))
    return float(dist.normal @ (vel[1] - vel[0]))


def numeric_drift(
    model: pin.Model, scratch: pin.Data, pair: CollisionPair, q: np.ndarray, v: np.ndarray, *,
    step: float = 1e-5,
) -> float:
    r"""delta-ddot at vdot = 0 by a central difference of delta-dot along v (exact to O(step^2)).

    Unlike the witness-point model, it accounts for the witness points sliding on the hulls
    (vertex-face, edge-edge features); it is wrong only when the closest features change within
    the step. Costs two forward kinematics and two fcl queries.

    .. math:: \ddot\delta|_{\dot v=0} \approx
        \frac{\dot\delta(q \oplus \epsilon v, v) - \dot\delta(q \ominus \epsilon v, v)}{2\epsilon}

    Args:
        model: Pinocchio model.
        scratch: a Pinocchio data of ``model`` used as workspace.
        pair: the body pair.
        q: configuration, shape (nq,).
        v: velocity, shape (nv,).
        step: displacement ``epsilon |v|`` of the difference, in [rad] or [m].
    """
    speed = float(np.linalg.norm(v))
    if speed < 1e-12:
        return 0.0
    eps = step / speed
    last = pair._last_normal
    up = pair_rate(model, scratch, pair, pin.integrate(model, q, eps * v), v)
    down = pair_rate(model, scratch, pair, pin.integrate(model, q, -eps * v), v)
    pair._last_normal = last
    return (up - down) / (2.0 * eps)
