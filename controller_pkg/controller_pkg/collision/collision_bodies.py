"""The collision bodies of a robot, built from its URDF collision geometry, looked up by name."""

import weakref

import numpy as np
import pinocchio as pin

from controller_pkg.collision.collision_body import CollisionBody
from controller_pkg.collision.collision_pair import CollisionPair
from controller_pkg.collision.shapes import (
    SHAPES,
    coal_bvh,
    convex_hull,
    fcl_bvh,
    fcl_convex,
    fcl_primitive,
    mesh_arrays,
)
from controller_pkg.errors import ConstraintDefinitionError, NameNotFound
from controller_pkg.robot_model import RobotModel


class CollisionBodies:
    """Collision bodies of a robot, built on first use and cached, looked up by name.

    A body is the collision geometry of one Pinocchio geometry object (``WAIST_R_S_0``) or of
    a whole link (``WAIST_R_S``: every geometry object attached to the link, merged).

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

    def pair(self, name1: str, name2: str) -> CollisionPair:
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
            prim = fcl_primitive(objs[0].geometry)
            if prim is not None:
                return CollisionBody(name, link, joint_id, objs[0].placement.copy(), prim,
                                     "primitive", np.zeros((0, 3)), objs[0].geometry.clone())
        verts, tris, offset = [], [], 0
        for g in objs:
            if fcl_primitive(g.geometry) is not None:
                raise ConstraintDefinitionError(
                    name, "a link made of several geometries must be made of meshes only"
                )
            v, t = mesh_arrays(g.geometry)
            # several geometries of a link are merged in the joint frame
            placement = g.placement if len(objs) > 1 else pin.SE3.Identity()
            verts.append(v @ placement.rotation.T + placement.translation)
            tris.append(t + offset)
            offset += len(v)
        verts, tris = np.vstack(verts), np.vstack(tris)
        placement = objs[0].placement.copy() if len(objs) == 1 else pin.SE3.Identity()
        if self.shape == "convex":
            points, hull_tris, hull = convex_hull(verts)
            return CollisionBody(name, link, joint_id, placement, fcl_convex(points, hull_tris),
                                 "convex", points, hull)
        return CollisionBody(name, link, joint_id, placement, fcl_bvh(verts, tris), "bvh", verts,
                             coal_bvh(verts, tris))


_BODIES: "weakref.WeakKeyDictionary[RobotModel, dict[str, CollisionBodies]]" = (
    weakref.WeakKeyDictionary()
)


def collision_bodies(robot: RobotModel, shape: str = "convex") -> CollisionBodies:
    """The shared :class:`CollisionBodies` of ``robot`` for ``shape`` (hulls built once)."""
    per_robot = _BODIES.setdefault(robot, {})
    if shape not in per_robot:
        per_robot[shape] = CollisionBodies(robot, shape)
    return per_robot[shape]
