"""A constraint of the QP: a geometry enforced by a formulation."""

from typing import NamedTuple

from controller_pkg.constraints.constraint import ConstraintGeometry
from controller_pkg.formulations.formulation import Formulation


class ConstraintPair(NamedTuple):
    r"""Geometry x formulation: the rows (10) of one constraint.

    .. math:: J_h \dot v \geq \text{lower}(h, \dot h, \text{gains}) \quad
        (\text{lower already includes } -\dot J_h v)

    Attributes:
        geometry: what is constrained (h, J_h, drift, bound).
        formulation: how it is enforced (gains, ODI).
    """

    geometry: ConstraintGeometry
    formulation: Formulation

    @property
    def name(self) -> str:
        """The geometry's name, which is the constraint's."""
        return self.geometry.name
