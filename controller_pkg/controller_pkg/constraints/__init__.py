r"""Constraint geometries: what is bounded, apart from how the bound is enforced.

Every geometry evaluates, at the state held by a ``KinematicsState`` and time t, rows signed
so that ``h >= 0`` is feasible. For POSITION rows (eq. 15)

.. math:: h = s\,(x(q) - b(t)), \quad \dot h = s\,(J_x v - \dot b), \quad
    \ddot h = J \dot v + \text{drift}

and for VELOCITY rows (eq. 16) ``h = s (\dot x(q, v) - b(t))`` with
:math:`\dot h = J \dot v + \text{drift}`; ``J`` and ``drift`` carry the sign ``s`` (+1 lower
bound, -1 upper bound) and the bound's derivative. A formulation (``controller_pkg.formulations``)
turns the rows into QP rows on vdot; any geometry composes with any formulation.

``GEOMETRIES`` maps a config's geometry type to its class; each class has
``from_config(name, robot, cfg)``. Each geometry also says what deceleration the robot can
give its rows (``achievable_deceleration``, from :class:`AccelerationCapacity`), which the
rows carry as ``a_max`` for the formulations that read it.
"""

from controller_pkg.constraints.acceleration_capacity import AccelerationCapacity
from controller_pkg.constraints.bound import Bound
from controller_pkg.constraints.cartesian_box import CartesianBox
from controller_pkg.constraints.collision_distance import CollisionDistance
from controller_pkg.constraints.com_polygon import ComPolygon
from controller_pkg.constraints.constraint import (
    ConstraintGeometry,
    ConstraintKind,
    ConstraintRows,
)
from controller_pkg.constraints.field_of_view import FieldOfView
from controller_pkg.constraints.joint_position_bounds import JointPositionBounds
from controller_pkg.constraints.joint_velocity_bounds import JointVelocityBounds
from controller_pkg.constraints.relative_velocity import RelativeVelocity

#: Geometry classes by config type.
GEOMETRIES: dict[str, type[ConstraintGeometry]] = {
    "joint_position": JointPositionBounds,
    "joint_velocity": JointVelocityBounds,
    "distance": CollisionDistance,
    "com_polygon": ComPolygon,
    "cartesian_box": CartesianBox,
    "relative_velocity": RelativeVelocity,
    "field_of_view": FieldOfView,
}

__all__ = [
    "GEOMETRIES",
    "AccelerationCapacity",
    "Bound",
    "CartesianBox",
    "CollisionDistance",
    "ComPolygon",
    "ConstraintGeometry",
    "ConstraintKind",
    "ConstraintRows",
    "FieldOfView",
    "JointPositionBounds",
    "JointVelocityBounds",
    "RelativeVelocity",
]
