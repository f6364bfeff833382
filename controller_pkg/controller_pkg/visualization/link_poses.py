"""World poses of every link of the robot (the URDF's links, locked ones included)."""

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from controller_pkg.robot_model import RobotModel


@dataclass(frozen=True)
class LinkPoseArray:
    """Poses of the links in the world frame, in :attr:`LinkPoses.names` order.

    Attributes:
        positions: link origins in [m], shape (k, 3).
        orientations: link orientations, unit quaternions xyzw, shape (k, 4).
    """

    positions: np.ndarray
    orientations: np.ndarray


def _K_map() -> tuple[np.ndarray, np.ndarray]:
    """K = 4 q q^T (xyzw order) as an affine map of the row-major entries of R."""
    A = np.zeros((4, 4, 3, 3))
    c = np.zeros((4, 4))
    diag = [(1, -1, -1), (-1, 1, -1), (-1, -1, 1)]
    for i in range(3):
        for a in range(3):
            A[i, i, a, a] = diag[i][a]
        A[3, 3, i, i] = 1.0
        c[i, i] = 1.0
    c[3, 3] = 1.0
    for i, j in ((0, 1), (0, 2), (1, 2)):  # x y, x z, y z: R_ij + R_ji
        A[i, j, i, j] = A[i, j, j, i] = A[j, i, i, j] = A[j, i, j, i] = 1.0
    for i, (a, b) in enumerate(((2, 1), (0, 2), (1, 0))):  # x w, y w, z w: R_ab - R_ba
        A[i, 3, a, b] = A[3, i, a, b] = 1.0
        A[i, 3, b, a] = A[3, i, b, a] = -1.0
    return A.reshape(16, 9), c.reshape(16)


_K_A, _K_C = _K_map()


def quaternions_xyzw(R: np.ndarray) -> np.ndarray:
    """Unit quaternions xyzw of rotation matrices, shape (k, 3, 3) -> (k, 4).

    For a rotation, :math:`K = 4 q q^T` with K affine in R (:func:`_K_map`), so the row of K
    with the largest diagonal term is q scaled by :math:`4 q_i` (far from zero): normalised,
    it is q, for any rotation (180-degree ones included).
    """
    K = (R.reshape(-1, 9) @ _K_A.T + _K_C).reshape(-1, 4, 4)
    rows = np.arange(len(K))
    q = K[rows, np.argmax(K[:, [0, 1, 2, 3], [0, 1, 2, 3]], axis=1)]
    q /= np.sqrt(np.einsum("ij,ij->i", q, q))[:, None]
    q[q[:, 3] < 0] *= -1.0  # w >= 0: one of the two signs, always
    return q


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products, shapes (k, 3) (np.cross costs several times more here)."""
    return np.column_stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]])


def quaternion_products(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products a b of quaternions xyzw, shapes (k, 4) -> (k, 4)."""
    av, aw, bv, bw = a[:, :3], a[:, 3:], b[:, :3], b[:, 3:]
    return np.hstack([aw * bv + bw * av + _cross(av, bv),
                      aw * bw - np.einsum("ij,ij->i", av, bv)[:, None]])


def rotated(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Vectors p rotated by unit quaternions q (xyzw), shapes (k, 4), (k, 3) -> (k, 3)."""
    u, w = q[:, :3], q[:, 3:]
    t = 2.0 * _cross(u, p)
    return p + w * t + _cross(u, t)


class LinkPoses:
    r"""The poses of the robot's links (Pinocchio BODY frames: one per URDF link) in the world.

    A viewer places each mesh of the URDF at the frame of its link, so one transform per link
    from the world draws the whole robot; joints locked out of the model keep their links as
    frames fixed at the reference posture. A link's pose is its joint's world pose composed with
    the link's constant placement on that joint (vectorised over the links, quaternions):

    .. math:: {}^0q_f = {}^0q_{j(f)} \otimes {}^jq_f, \quad
        {}^0p_f = {}^0q_{j(f)}\, {}^jp_f + {}^0p_{j(f)}

    Args:
        robot: the robot model.

    Attributes:
        names: link names, in the order of the poses.
        parent_joints: the Pinocchio joint of each link, shape (k,).
    """

    def __init__(self, robot: RobotModel):
        model = robot.model
        self.model = model
        frames = [f for f in model.frames if f.type == pin.FrameType.BODY]
        self.names = tuple(f.name for f in frames)
        self.parent_joints = np.array([f.parentJoint for f in frames])
        self._q = quaternions_xyzw(np.array([f.placement.rotation for f in frames]))
        self._p = np.array([f.placement.translation for f in frames])
        self._data = model.createData()

    def compose(self, orientations: np.ndarray, positions: np.ndarray) -> LinkPoseArray:
        """The link poses from the world poses of the joint frames.

        Args:
            orientations: world orientation of every joint frame (``oMi``), quaternions xyzw,
                shape (njoints, 4).
            positions: world position of every joint frame in [m], shape (njoints, 3).
        """
        qj = orientations[self.parent_joints]
        return LinkPoseArray(rotated(qj, self._p) + positions[self.parent_joints],
                             quaternion_products(qj, self._q))

    def from_data(self, data: pin.Data) -> LinkPoseArray:
        """The poses at the joint placements of ``data.oMi`` (e.g. the controller's cycle)."""
        H = np.array([M.homogeneous for M in data.oMi])
        return self.compose(quaternions_xyzw(H[:, :3, :3]), H[:, :3, 3])

    def at(self, q: np.ndarray) -> LinkPoseArray:
        """The poses at configuration ``q`` (Pinocchio layout, shape (nq,)): forward kinematics.

        Args:
            q: ``[base xyz, base quaternion xyzw, joints]`` as ``RobotModel`` lays it out.
        """
        pin.forwardKinematics(self.model, self._data, q)
        return self.from_data(self._data)
