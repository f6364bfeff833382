"""A constraint of the QP: a geometry enforced by a formulation, at a priority."""

from typing import NamedTuple

from controller_pkg.constraints.constraint import ConstraintGeometry
from controller_pkg.formulations.formulation import Formulation

#: Default priority by geometry: the robot's joint limits first, balance next, then what the
#: user asks of the arms, the head and the hands.
DEFAULT_PRIORITIES = {"joint_position": 1, "joint_velocity": 1, "support_polygon": 2,
                      "com_polygon": 3}
#: Default priority of every other geometry (distances, boxes, fields of view, velocities).
LOWEST_DEFAULT_PRIORITY = 4


class ConstraintPair(NamedTuple):
    r"""Geometry x formulation: the rows (10) of one constraint.

    .. math:: J_h \dot v \geq \text{lower}(h, \dot h, \text{gains}) \quad
        (\text{lower already includes } -\dot J_h v)

    Attributes:
        geometry: what is constrained (h, J_h, drift, bound).
        formulation: how it is enforced (gains, ODI).
        priority: its level when the QP must be relaxed (1 most important; see
            :mod:`controller_pkg.qp.lexicographic_relaxation`); None: the geometry's default,
            :data:`DEFAULT_PRIORITIES`.
    """

    geometry: ConstraintGeometry
    formulation: Formulation
    priority: int | None = None

    @property
    def level(self) -> int:
        """The priority, the geometry's default when none was given."""
        if self.priority is not None:
            return int(self.priority)
        return DEFAULT_PRIORITIES.get(self.geometry.geometry_name, LOWEST_DEFAULT_PRIORITY)

    @property
    def name(self) -> str:
        """The geometry's name, which is the constraint's."""
        return self.geometry.name
