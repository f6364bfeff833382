r"""Collision bodies for python-fcl, built from the robot's URDF collision geometry.

A body is the collision geometry of one Pinocchio geometry object (``WAIST_R_S_0``) or of a whole
link (``WAIST_R_S``: every geometry object attached to the link, merged). Meshes become convex
hulls (``fcl.Convex``, about 4 us a distance query, underestimates the mesh distance) built with
coal's ``buildConvexHull(True, "Qt")``, or BVH meshes (``fcl.BVHModel``, exact but about 40x
slower). Primitive shapes (box, sphere, cylinder, capsule) map onto their fcl counterparts.

The pair kinematics (:meth:`CollisionPair.kinematics`) take the distance as the distance between
the two witness points p1, p2 with the unit normal n from p1 to p2 (the model of mc_rtc's
collision constraint, jrl-umi3218/Tasks ``SelfCollisionConstr``):

.. math:: \delta = n^T (p_2 - p_1), \quad \dot\delta = n^T (v_2 - v_1) = J v

where v_i is the velocity of the point of body i at p_i. The Jacobian is exact for any pair of
convex bodies: the witness points slide on the surfaces, but orthogonally to n.

Drift (delta-ddot at vdot = 0), ``drift=`` of the constraints (:data:`DRIFT_MODELS`):

* ``"witness"`` (default). Take c_i fixed in body i, at p_i at this instant. While the closest
  features (vertex, edge, face) stay the same, :math:`\delta = n^T (c_2 - c_1)` holds along the
  motion (for a vertex-face pair n is the face normal, for edge-edge the common normal, for
  vertex-vertex (c2 - c1)/|c2 - c1|). Differentiating twice, with :math:`n^T \dot n = 0` and
  :math:`c_2 - c_1 = \delta n`, gives for every feature pair

  .. math:: \ddot\delta = n^T (a_2 - a_1) + 2 \dot n^T (v_2 - v_1) - \delta \|\dot n\|^2

  (a_i: classical accelerations of the body-fixed points at vdot = 0). It is exact, but needs
  the normal's rate. fcl does not report the features, so n-dot is measured: one more distance
  query with body 2's placement moved along the relative twist by eps seconds (no forward
  kinematics), n-dot = (n(eps) - n)/eps + w_1 x n, eps making body 2's witness point move
  NORMAL_STEP = 1 um. Its error is O(NORMAL_STEP / delta) relative (1e-6 m/s^2 on the test
  states), except when the closest features change within that micrometre (the distance's second
  derivative jumps there; the forward difference takes the side the motion goes to). About one
  fcl query more than ``"points"``.
  mc_rtc uses the same terms with n^T (a_2 - a_1) + n-dot^T (v_2 - v_1), n-dot the difference of
  the normals of two control cycles: one period late, and missing the factor 2 and the
  -delta |n-dot|^2 term (for a body rotating by w over a face through the witness point it
  gives 0 instead of -delta w^2).
* ``"points"``: the two points fixed in their bodies, n = (c2 - c1)/|c2 - c1|, i.e. the formula
  above with the vertex-vertex normal rate :math:`\dot n = (I - n n^T)(v_2 - v_1)/\delta`:
  :math:`n^T (a_2 - a_1) + \|(I - n n^T)(v_2 - v_1)\|^2 / \delta`. No extra query, but wrong for
  vertex-face and edge-edge features, the usual ones on hulls: it adds |tangential velocity|^2
  / delta where the face holds the normal (0.2 m/s^2 median error, up to 5 m/s^2, on arms-in
  states of JVRC-1 at 1 rad/s joint speeds).
* ``"numeric"``: central difference of delta-dot with full forward kinematics (reference;
  two forward kinematics and two queries).

The results are cached per :class:`~controller_pkg.kinematics.KinematicsState` stamp on the
(shared, see :meth:`CollisionBodies.pair`) pairs, so constraints on the same pairs pay once.
"""

import math
import warnings
import weakref
from dataclasses import dataclass

import coal
import fcl
import numpy as np
import pinocchio as pin

from controller_pkg.errors import ConstraintDefinitionError, NameNotFound
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel

#: Shapes a mesh can be turned into.
SHAPES = ("convex", "bvh")

#: Smallest |delta| in [m] used as the denominator of the tangential drift term ("points").
DELTA_FLOOR = 1e-3

#: Displacement in [m] of the witness points over the step of the normal's forward difference.
NORMAL_STEP = 1e-6

#: Lever arm in [m] that turns a body's angular speed into a displacement, to size that step.
ROTATION_ARM = 0.1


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
        self._pairs: dict[tuple[str, str], CollisionPair] = {}

    def pair(self, name1: str, name2: str) -> "CollisionPair":
        """The shared :class:`CollisionPair` of two bodies (one per ordered pair of names).

        Constraints built on the same bodies share it, and with it the per-cycle cache of
        :meth:`CollisionPair.kinematics`.

        Raises:
            NameNotFound: see :meth:`body`.
            ConstraintDefinitionError: both bodies move with the same joint.
        """
        key = (name1, name2)
        if key not in self._pairs:
            self._pairs[key] = CollisionPair(self.body(name1), self.body(name2))
        return self._pairs[key]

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
        # 4x4 geometry placements in their joint frames, None when the identity (merged links)
        self._place = tuple(
            None if b.placement.isIdentity() else b.placement.homogeneous.copy()
            for b in (body1, body2)
        )
        self._posed = None  # the _PairCycle whose poses the fcl objects hold
        self._model = None  # the model the column masks below were built for
        self._cache = (0, None)  # (KinematicsState stamp, _PairCycle)

    def _world_poses(self, data: pin.Data) -> tuple[np.ndarray, np.ndarray]:
        """4x4 world poses of the two geometries at ``data.oMi``."""
        H1 = data.oMi[self.body1.joint_id].homogeneous
        H2 = data.oMi[self.body2.joint_id].homogeneous
        P1, P2 = self._place
        return (H1 if P1 is None else H1 @ P1), (H2 if P2 is None else H2 @ P2)

    @staticmethod
    def _set_pose(obj: fcl.CollisionObject, H: np.ndarray):
        obj.setRotation(H[:3, :3])
        obj.setTranslation(H[:3, 3])

    def _query(self) -> tuple[float, np.ndarray, np.ndarray]:
        """Signed distance and witness points (world) from fcl, at the poses last set."""
        result = fcl.DistanceResult()
        d = fcl.distance(self._o1, self._o2, self._request, result)
        p1, p2 = result.nearest_points
        return d, p1, p2

    def distance(self, data: pin.Data) -> PairDistance:
        """Signed distance and witness points at the placements held by ``data.oMi``."""
        H1, H2 = self._world_poses(data)
        self._set_pose(self._o1, H1)
        self._set_pose(self._o2, H2)
        self._posed = None
        d, p1, p2 = self._query()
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
        :data:`DRIFT_MODELS` (see the module's docstring); each model's drift is computed
        once per stamp too.

        Returns:
            (PairKinematics with the ``drift`` model's drift, the PairDistance).
        """
        return pairs_kinematics([self], model, kin, drift)[0]


def pairs_kinematics(
    pairs: list[CollisionPair], model: pin.Model, kin: KinematicsState, drift: str = "witness"
) -> list[tuple[PairKinematics, PairDistance]]:
    """:meth:`CollisionPair.kinematics` of several pairs, computed together.

    The pairs not cached at ``kin.stamp`` share one batch of numpy products.
    """
    stamp = kin.stamp
    stale = [p for p in pairs if stamp == 0 or p._cache[0] != stamp]
    if stale:
        for pair, cycle in zip(stale, _pair_cycles(stale, model, kin.data, kin.v), strict=True):
            pair._cache = (stamp, cycle)
    out = []
    for p in pairs:
        cycle = p._cache[1]
        out.append((cycle.result(drift, kin), cycle.dist))
    return out


def _pair_cycles(
    pairs: list[CollisionPair], model: pin.Model, data: pin.Data, v: np.ndarray
) -> list["_PairCycle"]:
    """Query every pair, then the world twists, accelerations and Jacobian rows of all at once."""
    cycles = [_PairCycle(pair, data) for pair in pairs]
    masks = pairs[0]._masks(model) if len(pairs) == 1 else np.vstack(
        [p._masks(model) for p in pairs])
    vm = (masks * v).T
    # world spatial velocities [v_O; w] (v_O: velocity of the body point at the world origin)
    # and accelerations at vdot = 0 of the joints: J v and J-dot v restricted to each joint's
    # support; rows [body 2, body 1] of each pair
    V = (data.J @ vm).T.tolist()
    A = (data.dJ @ vm).T.tolist()
    W = []
    for k, c in enumerate(cycles):
        c.kinematics(V[2 * k + 1], V[2 * k], A[2 * k + 1], A[2 * k])
        W.append(c.n + c.pn2)
        W.append(c.n + c.pn1)
    G = np.array(W) @ data.J
    G *= masks
    rows = G[0::2] - G[1::2]
    for c, row in zip(cycles, rows, strict=True):
        c.J = row
    return cycles


class _PairCycle:
    """One pair at one kinematics state: the fcl query, the Jacobian row and the drift terms."""

    def __init__(self, pair: CollisionPair, data: pin.Data):
        self.pair = pair
        self.poses = H1, H2 = pair._world_poses(data)
        pair._set_pose(pair._o1, H1)
        pair._set_pose(pair._o2, H2)
        pair._posed = self
        d, p1, p2 = pair._query()
        self.x1, self.x2 = x1, x2 = p1.tolist(), p2.tolist()
        dx, dy, dz = x2[0] - x1[0], x2[1] - x1[1], x2[2] - x1[2]
        norm = math.sqrt(dx * dx + dy * dy + dz * dz)
        if norm > 1e-9:
            k = (1.0 if d >= 0.0 else -1.0) / norm
            n = [dx * k, dy * k, dz * k]
            normal = pair._last_normal = np.array(n)
        else:  # touching: the witness points coincide, keep the last direction
            normal = pair._last_normal
            n = normal.tolist()
        self.n, self.delta = n, float(d)
        self.pn1, self.pn2 = _cross(x1, n), _cross(x2, n)
        self.dist = PairDistance(float(d), p1, p2, normal)
        self._results: dict[str, PairKinematics] = {}

    def kinematics(self, V1, V2, A1, A2):
        """Rate and n^T (a_2 - a_1) from the joints' world twists V_i and accelerations A_i."""
        n, x1, x2, pn1, pn2 = self.n, self.x1, self.x2, self.pn1, self.pn2
        vo1, w1, vo2, w2 = V1[:3], V1[3:], V2[:3], V2[3:]
        vp1, vp2 = _add(vo1, _cross(w1, x1)), _add(vo2, _cross(w2, x2))
        self.dv = dv = [vp2[0] - vp1[0], vp2[1] - vp1[1], vp2[2] - vp1[2]]
        self.rate = _dot(n, dv)
        # n^T (a_2 - a_1), classical accelerations of the witness points fixed in their bodies
        self.n_acc = (_dot(n, A2[:3]) + _dot(pn2, A2[3:]) + _dot(n, _cross(w2, vp2))
                      - _dot(n, A1[:3]) - _dot(pn1, A1[3:]) - _dot(n, _cross(w1, vp1)))
        self.twists = (vo1, w1), (vo2, w2)

    def result(self, drift: str, kin: KinematicsState) -> PairKinematics:
        """The PairKinematics with the ``drift`` model's drift (computed once)."""
        res = self._results.get(drift)
        if res is None:
            if drift == "witness":
                value = self.n_acc + self._normal_terms()
            elif drift == "points":
                n, dv, rate = self.n, self.dv, self.rate
                tx, ty, tz = dv[0] - n[0] * rate, dv[1] - n[1] * rate, dv[2] - n[2] * rate
                d = self.delta
                denom = max(abs(d), DELTA_FLOOR) * (1.0 if d >= 0.0 else -1.0)
                value = self.n_acc + (tx * tx + ty * ty + tz * tz) / denom
            elif drift == "numeric":
                pair = self.pair
                if getattr(pair, "_scratch_model", None) is not pair._model:
                    pair._scratch = pair._model.createData()
                    pair._scratch_model = pair._model
                value = numeric_drift(pair._model, pair._scratch, pair, kin.q, kin.v)
            else:
                raise ValueError(f"drift model '{drift}' not in {list(DRIFT_MODELS)}")
            res = self._results[drift] = PairKinematics(
                self.delta, self.dist.normal, self.rate, self.J, value
            )
        return res

    def _normal_terms(self) -> float:
        r"""2 n-dot^T (v_2 - v_1) - delta |n-dot|^2, n-dot from one more query a step ahead.

        The normal's rate is that of the normal with body 1 held still and body 2 moved by the
        relative twist (its world twist minus body 1's), plus the rotation of body 1:
        :math:`\dot n = (n(\epsilon) - n) / \epsilon + \omega_1 \times n`. Only body 2's
        placement is moved (no forward kinematics); eps is sized so that the witness point of
        body 2 moves by NORMAL_STEP relative to body 1.
        """
        (vo1, w1), (vo2, w2) = self.twists
        n = self.n
        nd = _cross(w1, n)
        vo = [vo2[0] - vo1[0], vo2[1] - vo1[1], vo2[2] - vo1[2]]
        w = [w2[0] - w1[0], w2[1] - w1[1], w2[2] - w1[2]]
        vrel = _add(vo, _cross(w, self.x2))
        speed = max(_dot(vrel, vrel), _dot(w, w) * ROTATION_ARM**2)
        pair = self.pair
        if speed > 1e-18:
            eps = NORMAL_STEP / math.sqrt(speed)
            H1, H2 = self.poses
            if pair._posed is not self:
                pair._set_pose(pair._o1, H1)
            pair._posed = None
            # R' = (I + eps [w]x) R: first order, its O(eps^2) non-orthogonality moves the
            # normal by O(eps^2), i.e. n-dot by O(eps), as the forward difference itself
            r0, r1, r2, t2 = H2.T.tolist()  # columns (4-lists; the helpers use 0..2)
            c0, c1, c2 = _cross(w, r0), _cross(w, r1), _cross(w, r2)
            pair._o2.setRotation(np.array((
                (r0[0] + eps * c0[0], r1[0] + eps * c1[0], r2[0] + eps * c2[0]),
                (r0[1] + eps * c0[1], r1[1] + eps * c1[1], r2[1] + eps * c2[1]),
                (r0[2] + eps * c0[2], r1[2] + eps * c1[2], r2[2] + eps * c2[2]))))
            pair._o2.setTranslation(np.array(_add(t2, _scale(_add(vo, _cross(w, t2)), eps))))
            d, p1, p2 = pair._query()
            y1, y2 = p1.tolist(), p2.tolist()
            dx, dy, dz = y2[0] - y1[0], y2[1] - y1[1], y2[2] - y1[2]
            norm = math.sqrt(dx * dx + dy * dy + dz * dz)
            if norm > 1e-9 and (d >= 0.0) == (self.delta >= 0.0):
                k = (1.0 if d >= 0.0 else -1.0) / (norm * eps)
                inv = 1.0 / eps
                nd = [nd[0] + dx * k - n[0] * inv, nd[1] + dy * k - n[1] * inv,
                      nd[2] + dz * k - n[2] * inv]
            # else touching or crossing within the step: keep the rotation of body 1 only
            # A normal can only turn with the bodies or as the witness points slide:
            # |n-dot| <= |w1| + |w2 - w1| + |v_rel| / delta. Faster means the closest features
            # changed inside the step (a jump, not a rate): use the point-to-point rate then.
            limit = 2.0 * (math.sqrt(_dot(w1, w1)) + math.sqrt(_dot(w, w))
                           + math.sqrt(_dot(vrel, vrel)) / max(abs(self.delta), 1e-3))
            if _dot(nd, nd) > limit * limit:
                dv = self.dv
                along = _dot(dv, n)
                nd = _scale([dv[0] - along * n[0], dv[1] - along * n[1], dv[2] - along * n[2]],
                            1.0 / max(abs(self.delta), 1e-3))
        return 2.0 * _dot(nd, self.dv) - self.delta * _dot(nd, nd)


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _add(a, b):
    return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]


def _scale(a, s):
    return [a[0] * s, a[1] * s, a[2] * s]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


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


#: Ways of computing the distance drift (see the module's docstring).
DRIFT_MODELS = ("witness", "points", "numeric")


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
