r"""What acceleration the robot can give a constraint row this cycle: its deceleration budget.

A formulation that latches gains (adaptive gains, eq. 27) asks a row for a deceleration set by
the state at the latch; this module says how much the robot can give, per row, from the model:

- a joint j alone (the row :math:`\ddot q_j`) gets, at the torque limit after this state's
  gravity and velocity torques, :math:`a_j = (\tau_{max,j} - |N_j(q, v)|) / M_{jj}`, and no more
  than reverses its velocity range in a few control periods,
  :math:`2 \dot q_{max,j} / (n\,dt)` with n = :data:`VELOCITY_REVERSAL_PERIODS` (the actuator's
  servo, not the torque, limits the distal joints: JVRC-1's wrist would give 7e4 rad/s^2);
  the base and the joints that carry a contact (the legs) have no figure (inf: no budget):
  their acceleration moves the base, which the contacts and the balance hold, so what a
  stance knee can be given is not its torque over its inertia. (They had 0 before, and with
  a joint-limit row on every joint the budget's early activation, :math:`\dot h^2 \geq
  a_{max} h`, then put a leg's rows in the QP at any approach, a noise's, anywhere in its
  range: they toggled in and out every few cycles with rate_min's gains);
- any other row :math:`\ddot h = J \dot v + \ldots` gets the largest :math:`J \dot v` over the
  ellipsoid :math:`\sum_j (\dot v_j / a_j)^2 \leq 1` inscribed in the box
  :math:`|\dot v_j| \leq a_j`, over the joints that have a figure,

  .. math:: a_{row} = \| J_{a} \odot a \|_2

  exact for one joint, between the best single joint and the box for several (conservative:
  the box's corner would need every joint at its limit at once, and the inertia couples them);
  a row that moves none of them (the base's, the legs' alone) has no figure either (inf);
- a CoM row (:meth:`com_rows`) gets what the ZMP allows, see there.

The figures are computed once per cycle (:meth:`update`, O(nv)) and per row in O(nv); the
support polygon once per (re)start (:meth:`reset`).
"""

from collections.abc import Sequence

import numpy as np

from controller_pkg.contacts.foot_contact import sole_corners
from controller_pkg.kinematics import KinematicsState, make_kinematics
from controller_pkg.robot_model import RobotModel

#: Control periods in which a joint may reverse its whole velocity range (-v_max to v_max).
VELOCITY_REVERSAL_PERIODS = 4
#: Share of the ZMP's room a CoM row may use to decelerate; the rest is kept for the tasks'
#: own CoM motion and the model's errors (a ZMP on the sole's edge tips the foot). Measured on
#: the seed-0 campaign's moving CoM polygons (4 s, JVRC-1): 0.5 left them 1.5-2.5 mm out,
#: 0.8 1.2-1.4 mm, with no relaxed cycle and no fall either way.
ZMP_ROOM_SHARE = 0.8
#: Smallest CoM height above the soles used in the ZMP figure [m] (a fallen robot's rows).
MIN_COM_HEIGHT = 0.05


def support_joints(robot: RobotModel, contacts) -> np.ndarray:
    """Velocity indices of the actuated joints between the base and any contact's body."""
    model, out = robot.model, set()
    for c in contacts:
        j = getattr(c, "joint_id", 0)
        while j > 1:  # joint 1 is the floating base
            out.update(range(model.joints[j].idx_v, model.joints[j].idx_v + model.joints[j].nv))
            j = model.parents[j]
    return np.array(sorted(out), dtype=int)


class AccelerationCapacity:
    r"""Per-cycle deceleration figures of the robot's rows (module docstring).

    Args:
        robot: the robot model.
        contacts: the contacts (their ``joint_id``, ``joint_to_sole`` and sole ``corners``
            give the support polygon, taken at the reference configuration until
            :meth:`reset`; a contact without corners only removes its chain).
        tau_max: torque limits in [Nm], shape (n_joints,).
        dt: control period in [s].
    """

    def __init__(self, robot: RobotModel, contacts: Sequence, tau_max: np.ndarray,
                 dt: float):
        self.robot = robot
        self._tau_max = np.asarray(tau_max, dtype=float)
        counted = np.zeros(robot.nv)
        counted[6:] = 1.0
        counted[support_joints(robot, contacts)] = 0.0
        self._counted = counted  # 1 where a joint's acceleration counts
        self._servo = 2.0 * robot.limits.v_max / (VELOCITY_REVERSAL_PERIODS * dt)
        self._g = float(np.linalg.norm(robot.model.gravity.linear))
        self._contacts = list(contacts)
        #: per velocity index, [unit/s^2]: inf (no figure) for the base and the joints
        #: carrying a contact
        self.joint = np.where(counted > 0.0, 0.0, np.inf)
        self._joint_counted = np.zeros(robot.nv)  # joint, 0 where it has no figure
        #: the support polygon's corners in the world, shape (k, 3) (k = 0: no contact)
        self.corners = np.zeros((0, 3))
        self._corners_xy_T, self._ground = np.zeros((2, 0)), 0.0
        self._g_over_z = 0.0  # g over the CoM's height above the soles [1/s^2]
        self._com_xy = np.zeros(2)
        self.reset(make_kinematics(robot, robot.q_reference.copy(), np.zeros(robot.nv)))

    def reset(self, kin: KinematicsState) -> None:
        """Take the support polygon from the soles at ``kin``, at each (re)start.

        The feet in contact do not move while standing (as for :class:`SupportPolygon`).
        """
        corners = sole_corners(self._contacts, kin)
        if corners.size:
            self.corners = corners
            self._corners_xy_T = self.corners[:, :2].T.copy()
            self._ground = float(self.corners[:, 2].mean())

    def update(self, kin: KinematicsState) -> "AccelerationCapacity":
        """The figures at ``kin`` (kinematics and dynamics updated); returns self."""
        d = kin.data
        a = self._joint_counted[6:]
        np.divide(self._tau_max - np.abs(d.nle[6:]), np.diagonal(d.M)[6:], out=a)
        np.minimum(a, self._servo, out=a)
        np.maximum(a, 0.0, out=a)
        a *= self._counted[6:]
        np.copyto(self.joint, self._joint_counted, where=self._counted > 0.0)
        com = d.com[0]
        self._g_over_z = self._g / max(com[2] - self._ground, MIN_COM_HEIGHT)
        self._com_xy = com[:2].copy()
        return self

    def along(self, J: np.ndarray) -> np.ndarray:
        r"""Rows' figures :math:`\|J \odot a\|_2` in [unit/s^2], shape (m,), for J (m, nv).

        Over the joints that have a figure; inf for a row that moves none of them.
        """
        J2 = np.square(J)
        a = np.sqrt(J2 @ np.square(self._joint_counted))
        return np.where(J2 @ self._counted > 0.0, a, np.inf)

    def com_rows(self, normals: np.ndarray) -> np.ndarray | None:
        r"""Deceleration of CoM rows :math:`h_k = n_k^T c_{xy} - b_k` the ZMP allows, (m,).

        With the CoM at height z above the soles, no vertical acceleration and no change of
        angular momentum (the linear inverted pendulum), the ZMP is
        :math:`p = c_{xy} - (z / g)\, \ddot c_{xy}`, so the row's deceleration
        :math:`n_k^T \ddot c_{xy}` reaches :math:`(g / z)\,(n_k^T c_{xy} - n_k^T p)`, largest
        with the ZMP at the support polygon's corner furthest along :math:`-n_k`:

        .. math:: a_k = s\,\frac{g}{z}\,\bigl(n_k^T c_{xy} - \min_{p \in S} n_k^T p\bigr)

        with s = :data:`ZMP_ROOM_SHARE`. None without contacts (no support polygon).
        """
        if not self.corners.size:
            return None
        room = normals @ self._com_xy - (normals @ self._corners_xy_T).min(axis=1)
        return (ZMP_ROOM_SHARE * self._g_over_z) * np.maximum(room, 0.0)
