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


def quaternions_xyzw(R: np.ndarray) -> np.ndarray:
    """Unit quaternions xyzw of rotation matrices, shape (k, 3, 3) -> (k, 4).

    For a rotation, :math:`K = 4 q q^T` with K built linearly from R (below, xyzw order), so
    the row of K with the largest diagonal term is q scaled by :math:`4 q_i` (far from zero):
    normalised, it is q, for any rotation (180-degree ones included).
    """
    r00, r01, r02 = R[:, 0, 0], R[:, 0, 1], R[:, 0, 2]
    r10, r11, r12 = R[:, 1, 0], R[:, 1, 1], R[:, 1, 2]
    r20, r21, r22 = R[:, 2, 0], R[:, 2, 1], R[:, 2, 2]
    K = np.stack([
        np.stack([1 + r00 - r11 - r22, r01 + r10, r02 + r20, r21 - r12], axis=1),
        np.stack([r01 + r10, 1 - r00 + r11 - r22, r12 + r21, r02 - r20], axis=1),
        np.stack([r02 + r20, r12 + r21, 1 - r00 - r11 + r22, r10 - r01], axis=1),
        np.stack([r21 - r12, r02 - r20, r10 - r01, 1 + r00 + r11 + r22], axis=1),
    ], axis=1)
    best = np.argmax(np.diagonal(K, axis1=1, axis2=2), axis=1)
    q = K[np.arange(len(R)), best]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q * np.where(q[:, 3:] < 0, -1.0, 1.0)  # w >= 0: one of the two signs, always


class LinkPoses:
    r"""The poses of the robot's links (Pinocchio BODY frames: one per URDF link) in the world.

    A viewer places each mesh of the URDF at the frame of its link, so one transform per link
    from the world draws the whole robot; joints locked out of the model keep their links as
    frames fixed at the reference posture. A link's pose is its joint's placement composed with
    the link's constant placement on that joint (vectorised over the links):

    .. math:: {}^0R_f = {}^0R_{j(f)}\, {}^jR_f, \quad
        {}^0p_f = {}^0R_{j(f)}\, {}^jp_f + {}^0p_{j(f)}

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
        self._R = np.array([f.placement.rotation for f in frames])
        self._p = np.array([f.placement.translation for f in frames])
        self._data = model.createData()

    def compose(self, rotations: np.ndarray, translations: np.ndarray) -> LinkPoseArray:
        """The link poses from the world placements of the joints.

        Args:
            rotations: world orientation of every joint frame (``oMi``), shape (njoints, 3, 3).
            translations: world position of every joint frame, shape (njoints, 3).
        """
        Rj = rotations[self.parent_joints]
        positions = np.einsum("kab,kb->ka", Rj, self._p) + translations[self.parent_joints]
        return LinkPoseArray(positions, quaternions_xyzw(Rj @ self._R))

    def from_data(self, data: pin.Data) -> LinkPoseArray:
        """The poses at the joint placements of ``data.oMi`` (e.g. the controller's cycle)."""
        H = np.array([M.homogeneous for M in data.oMi])
        return self.compose(H[:, :3, :3], H[:, :3, 3])

    def at(self, q: np.ndarray) -> LinkPoseArray:
        """The poses at configuration ``q`` (Pinocchio layout, shape (nq,)): forward kinematics.

        Args:
            q: ``[base xyz, base quaternion xyzw, joints]`` as ``RobotModel`` lays it out.
        """
        pin.forwardKinematics(self.model, self._data, q)
        return self.from_data(self._data)
