"""One rigid collision body, with its geometry for both distance engines."""

from dataclasses import dataclass

import coal
import fcl
import numpy as np
import pinocchio as pin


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
        coal_geometry: the same geometry for coal (``coal.ConvexBase`` hull,
            ``coal.BVHModelOBBRSS`` mesh or primitive), in the same frame.
    """

    name: str
    link: str
    joint_id: int
    placement: pin.SE3
    geometry: fcl.CollisionGeometry
    shape: str
    vertices: np.ndarray
    coal_geometry: coal.CollisionGeometry
