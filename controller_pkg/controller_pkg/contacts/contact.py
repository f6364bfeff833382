"""Base of contacts: a kinematic equality on vdot plus contact forces in friction cones."""

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from controller_pkg.fast_init import fast_init
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel


@fast_init
@dataclass(frozen=True)
class ContactRows:
    r"""A contact evaluated at the current state.

    .. math:: J \dot v = \text{rhs}, \qquad
        F f \geq 0, \qquad \text{EoM term } J_f^T f

    Attributes:
        J: Jacobian of the constrained contact velocity, shape (m, nv).
        rhs: right-hand side of the equality on vdot, shape (m,).
        force_jacobian: translational Jacobians of the force points (each in the axes its force
            is expressed in), stacked, shape (3k, nv).
        friction: friction-cone rows on the force vector f (in the frame the force Jacobian uses),
            shape (r, 3k).
    """

    J: np.ndarray
    rhs: np.ndarray
    force_jacobian: np.ndarray
    friction: np.ndarray


class Contact(ABC):
    """A contact between a robot body and the environment.

    Subclasses set ``n_equalities``, ``n_forces`` (3 per force point) and ``n_friction_rows``
    (constant: the QP keeps its shape) and implement :meth:`evaluate`.

    Args:
        name: contact name (unique in a controller).
    """

    n_equalities: int = 0
    n_forces: int = 0
    n_friction_rows: int = 0

    def __init__(self, name: str):
        self.name = name

    @abstractmethod
    def evaluate(self, robot: RobotModel, kin: KinematicsState) -> ContactRows:
        """Rows of the contact at the state held by ``kin``."""
