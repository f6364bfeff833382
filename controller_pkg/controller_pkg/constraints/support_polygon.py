"""Balance: the CoM inside the support polygon of the feet in contact (a ComPolygon of them)."""

import numpy as np

from controller_pkg.constraints.bound import Bound
from controller_pkg.constraints.com_polygon import BOUND_LIMITS, ComPolygon
from controller_pkg.contacts.foot_contact import sole_corners
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.kinematics import KinematicsState, make_kinematics
from controller_pkg.robot_model import RobotModel


def support_hull(contacts, kin: KinematicsState) -> np.ndarray:
    """Ground-plane hull of the contacts' sole corners at ``kin``, counter-clockwise, (k, 2)."""
    from scipy.spatial import ConvexHull  # here: nodes without balance rows skip its import

    points = sole_corners(contacts, kin)[:, :2]
    return points[ConvexHull(points).vertices]


class SupportPolygon(ComPolygon):
    r"""The CoM's ground projection inside the convex hull of the sole corners, shrunk by a margin.

    The hull is taken from the contacts' sole corners at the robot's reference configuration
    when built, and again from the estimated state each time the controller (re)starts (the
    feet in contact do not move while standing); the rows are those of :class:`ComPolygon`:

    .. math:: h_k = n_k^T c_{xy} - (n_k^T v_k + \text{margin}) \geq 0

    Args:
        name: constraint name.
        robot: the robot model.
        contacts: the foot contacts (``joint_id``, ``joint_to_sole``, ``corners``).
        margin: inward margin in [m], >= 0.
    """

    geometry_name = "support_polygon"

    def __init__(self, name: str, robot: RobotModel, contacts, margin: float = 0.02):
        if not contacts:
            raise ConstraintDefinitionError(f"{name}.contacts", "balance needs foot contacts")
        self.contacts = list(contacts)
        self.margin = float(margin)
        kin = make_kinematics(robot, robot.q_reference.copy(), np.zeros(robot.nv))
        super().__init__(name, robot, self._hull(kin), margin)

    def _hull(self, kin: KinematicsState) -> np.ndarray:
        return support_hull(self.contacts, kin)

    def reset(self, robot: RobotModel, kin: KinematicsState) -> None:
        """Take the polygon from the feet where the (re)started controller estimates them."""
        del robot
        V = self._hull(kin)
        if V.shape != self.vertices.shape:
            return  # another vertex count would change the QP's shape: keep the first polygon
        E = np.roll(V, -1, axis=0) - V
        N = np.column_stack([-E[:, 1], E[:, 0]]) / np.linalg.norm(E, axis=1)[:, None]
        self.vertices, self.normals = V, N
        self.bound = Bound(np.einsum("ij,ij->i", N, V) + self.margin, self.name, BOUND_LIMITS)
