"""Floating base from the IMU and the leg kinematics anchored at the feet in contact."""

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from controller_pkg.errors import ConfigurationError, EstimationError
from controller_pkg.estimator.estimator import (
    EstimatedState,
    ImuReading,
    StateEstimator,
    checked_vector,
)
from controller_pkg.estimator.joint_velocity_filter import JointVelocityFilter
from controller_pkg.robot_model import RobotModel

_LOCAL = pin.ReferenceFrame.LOCAL
YAW_SOURCES = ("kinematics", "imu")
BASE_VELOCITY_SOURCES = ("contact_jacobian", "gyro", "finite_difference")


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (``np.cross`` costs about 35 us on such small inputs)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _quat_mul(a, b) -> tuple[float, float, float, float]:
    """Hamilton product a * b of two quaternions given as xyzw floats."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def _quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of the unit quaternion (x, y, z, w), shape (3, 3)."""
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ])


class Anchor:
    """A frame of the robot (a sole) whose world pose is fixed while it is in contact.

    Args:
        name: anchor (contact) name.
        robot: the robot model.
        frame: the frame the anchor is attached to.
        offset: position of the anchor in ``frame`` in [m], shape (3,).
    """

    def __init__(self, name: str, robot: RobotModel, frame: str, offset=(0.0, 0.0, 0.0)):
        self.name = name
        self.frame_id = robot.frame_id(frame)
        f = robot.model.frames[self.frame_id]
        self.joint_id = f.parentJoint
        self.joint_to_anchor = f.placement * pin.SE3(np.eye(3), np.asarray(offset, float))
        self.R_ja = self.joint_to_anchor.rotation.copy()
        self.p_ja = self.joint_to_anchor.translation.copy()
        self._action_inv = self.joint_to_anchor.inverse().toActionMatrix()
        #: world pose, set when contact begins; None while not anchored
        self.world: pin.SE3 | None = None
        self.world_yaw = 0.0
        self.active = True

    def place(self, world_pose: pin.SE3 | None) -> None:
        """Fix the anchor's world pose (None: anchor again at the next sample)."""
        self.world = None if world_pose is None else world_pose.copy()
        if world_pose is not None:
            R = world_pose.rotation
            self.world_yaw = math.atan2(R[1, 0], R[0, 0])
            self.p_world = world_pose.translation.copy()
            self.R_world = R.copy()


class KinematicInertialEstimator(StateEstimator):
    r"""Kinematic-inertial observer (paper ref. [29]): IMU tilt + anchored leg kinematics.

    Orientation: roll and pitch of the base from the IMU quaternion; yaw from the kinematics of
    the anchors (``yaw="kinematics"``: the yaw that puts the anchored feet at the yaw they had
    when contact began) or from the IMU (``yaw="imu"``). Position: each anchor's world pose
    :math:`{}^W T_a` is fixed when its contact begins, and

    .. math:: p_b = \frac{1}{k} \sum_a \left({}^W p_a - R_b \, {}^b p_a(q_j)\right)

    Base velocity (in the base frame): from the contact Jacobians (anchors at rest,
    :math:`J_{a,b} \nu + J_{a,j} \dot q = 0`; :math:`J_{a,b}` is the action matrix of the base
    seen from the anchor, so :math:`\nu = -\mathrm{Ad}({}^bT_a) J_{a,j} \dot q`, averaged over the
    anchors), optionally with the angular part from the gyro, or by finite difference of the
    base pose.
    Joint velocities: :class:`JointVelocityFilter`.

    At the first sample (and after :meth:`reset`) anchors are placed so that the base is at
    ``initial_base_xy`` and the lowest anchor at ``ground_height``; :meth:`set_anchor` places
    one explicitly.

    Args:
        robot: the robot model.
        anchors: the anchors (feet), all in contact at start.
        yaw: "kinematics" or "imu".
        base_velocity: "contact_jacobian", "gyro" (angular from the gyro, linear from the
            contacts) or "finite_difference".
        velocity_cutoff_hz: joint velocity low-pass cut-off in [Hz] (0: none).
        imu_tilt_tolerance: largest angle in [rad] between the IMU's vertical and the one the
            anchored feet give; an IMU sample beyond it is an outlier, counted, and the feet's
            orientation is used instead (0: no check). Default 5 degrees: ankle compliance
            and sole deflection stay well below it, a failing or bumped IMU does not.
        ground_height: height of the ground in [m].
        initial_base_xy: base position in the ground plane at start in [m], shape (2,).
    """

    def __init__(self, robot: RobotModel, anchors: Sequence[Anchor], *,
                 yaw: str = "kinematics",
                 base_velocity: str = "contact_jacobian", velocity_cutoff_hz: float = 0.0,
                 ground_height: float = 0.0, initial_base_xy=(0.0, 0.0),
                 imu_tilt_tolerance: float = 0.0873):
        if yaw not in YAW_SOURCES:
            raise ConfigurationError("estimator.yaw", f"one of {YAW_SOURCES}, got {yaw!r}")
        if base_velocity not in BASE_VELOCITY_SOURCES:
            raise ConfigurationError(
                "estimator.base_velocity", f"one of {BASE_VELOCITY_SOURCES}, got {base_velocity!r}"
            )
        if not anchors:
            raise ConfigurationError("estimator.anchors", "at least one anchor (foot) is needed")
        if not (np.isfinite(imu_tilt_tolerance) and 0 <= imu_tilt_tolerance < math.pi):
            raise ConfigurationError("estimator.imu_tilt_tolerance",
                                     f"must be in [0, pi) [rad], got {imu_tilt_tolerance}")
        self.imu_tilt_tolerance = float(imu_tilt_tolerance)
        self._tilt_cos = math.cos(self.imu_tilt_tolerance)
        #: IMU samples whose tilt the anchored feet contradicted (replaced), cumulative
        self.imu_outliers = 0
        xy = np.asarray(initial_base_xy, dtype=float)
        if xy.shape != (2,) or not np.all(np.isfinite(xy)) or not np.isfinite(ground_height):
            raise ConfigurationError("estimator.initial_base_xy", "expected 2 finite values [m]")
        self.robot = robot
        self.anchors = {a.name: a for a in anchors}
        self.yaw_source, self.base_velocity_source = yaw, base_velocity
        self.ground_height, self.initial_base_xy = float(ground_height), xy
        self.velocity = JointVelocityFilter(robot.n_joints, velocity_cutoff_hz)
        self._data = robot.model.createData()
        self._qb = pin.neutral(robot.model)  # base at identity: leg kinematics in base frame
        self._vb = np.zeros(robot.nv)
        imu = robot.model.frames[robot.imu_frame_id]
        # an IMU on a link past a joint (a torso, a head) sees the base through the joints:
        # its placement in the base frame is read from the kinematics of every sample
        self._imu_joint = imu.parentJoint
        self._imu_on_base = imu.parentJoint == 1
        self._R_ji = imu.placement.rotation.copy()
        self._R_bi = self._R_ji.copy()  # base -> IMU rotation (of the last sample if moving)
        self._imu_rotated = not (self._imu_on_base and np.allclose(self._R_ji, np.eye(3)))
        # R_b = R_imu R_bi^T: the quaternion of R_bi^T (xyzw), applied on the right
        qi = pin.Quaternion(self._R_ji).coeffs()
        self._imu_to_base = (-float(qi[0]), -float(qi[1]), -float(qi[2]), float(qi[3]))
        self.reset()

    def reset(self) -> None:
        """See :meth:`StateEstimator.reset`: anchors are placed again at the next sample."""
        self.velocity.reset()
        for a in self.anchors.values():
            a.place(None)
        self._previous = None

    def set_contacts(self, names: Sequence[str]) -> None:
        """Anchors in contact from now on; a newly active one is anchored at the next sample."""
        unknown = set(names) - set(self.anchors)
        if unknown:
            raise ConfigurationError("estimator.contacts", f"unknown anchors {sorted(unknown)}")
        for name, a in self.anchors.items():
            active = name in names
            if active and not a.active:
                a.place(None)
            a.active = active

    def set_anchor(self, name: str, world_pose: pin.SE3) -> None:
        """Place anchor ``name`` at ``world_pose`` (e.g. a foot's known pose on the ground)."""
        if name not in self.anchors:
            raise ConfigurationError("estimator.anchors", f"unknown anchor {name!r}")
        self.anchors[name].place(world_pose)

    def estimate(self, t: float, joint_positions, imu: ImuReading) -> EstimatedState:
        """See :meth:`StateEstimator.estimate`."""
        robot = self.robot
        qj = checked_vector(joint_positions, robot.n_joints, "joint_positions")
        quat = checked_vector(imu.quaternion_xyzw, 4, "imu.quaternion_xyzw")
        gyro = checked_vector(imu.gyro, 3, "imu.gyro")
        x, y, z, w = quat.tolist()
        norm = math.sqrt(x * x + y * y + z * z + w * w)
        if abs(norm - 1.0) > 0.1:
            raise EstimationError(f"imu.quaternion_xyzw: not a unit quaternion (norm {norm})")
        if not math.isfinite(t):
            raise EstimationError(f"time is not finite: {t}")
        active = [a for a in self.anchors.values() if a.active]
        if not active:
            raise EstimationError("no anchor in contact: the base position is unobservable")
        qd = self.velocity.update(t, qj)
        model, data = robot.model, self._data
        qb, vb = self._qb, self._vb
        qb[7:] = qj
        vb[6:] = qd
        pin.forwardKinematics(model, data, qb, vb)  # base at rest: anchor motion from joints
        # anchor poses in the base frame, as (R, p) numpy pairs (cheaper than SE3 products)
        base_anchor = []
        for a in active:
            H = data.oMi[a.joint_id].homogeneous
            R_bj, p_bj = H[:3, :3], H[:3, 3]
            base_anchor.append((R_bj, R_bj @ a.R_ja, p_bj + R_bj @ a.p_ja, p_bj))
        # orientation: IMU (as a quaternion, xyzw floats), then yaw from the anchors
        x, y, z, w = x / norm, y / norm, z / norm, w / norm
        if not self._imu_on_base:
            self._R_bi = data.oMi[self._imu_joint].rotation @ self._R_ji
            imu_to_base = tuple(float(c) for c in pin.Quaternion(self._R_bi.T).coeffs())
            x, y, z, w = _quat_mul((x, y, z, w), imu_to_base)
        elif self._imu_rotated:
            x, y, z, w = _quat_mul((x, y, z, w), self._imu_to_base)
        R_b = _quat_matrix(x, y, z, w)
        anchored = [(a, ba) for a, ba in zip(active, base_anchor, strict=True)
                    if a.world is not None]
        if self.imu_tilt_tolerance > 0 and anchored:
            # the world vertical in base axes, by the anchored feet: R_ba^T R_wa^T e_z
            z_kin = sum(R_ba.T @ a.R_world[2] for a, (_, R_ba, _, _) in anchored)
            cos = float(R_b[2] @ z_kin) / float(np.linalg.norm(z_kin))
            if cos < self._tilt_cos:
                # the IMU tilts where the feet on the ground say it does not: use the feet
                self.imu_outliers += 1
                a, (_, R_ba, _, _) = anchored[0]
                R_b = a.R_world @ R_ba.T
                x, y, z, w = (float(c) for c in pin.Quaternion(R_b).coeffs())
        if self.yaw_source == "kinematics" and anchored:
            s_sum = c_sum = 0.0
            for a, (_, R_ba, _, _) in anchored:
                col = R_ba[:, 0]
                psi = a.world_yaw - math.atan2(float(R_b[1] @ col), float(R_b[0] @ col))
                s_sum += math.sin(psi)
                c_sum += math.cos(psi)
            half = 0.5 * math.atan2(s_sum, c_sum)
            x, y, z, w = _quat_mul((0.0, 0.0, math.sin(half), math.cos(half)), (x, y, z, w))
            R_b = _quat_matrix(x, y, z, w)
        # position from the anchored feet, or initial placement
        if anchored:
            p_b = np.zeros(3)
            for a, (_, _, p_ba, _) in anchored:
                p_b += a.p_world - R_b @ p_ba
            p_b /= len(anchored)
        else:
            heights = [float(R_b[2] @ p_ba) for _, _, p_ba, _ in base_anchor]
            p_b = np.array([*self.initial_base_xy, self.ground_height - min(heights)])
        new = [a for a in active if a.world is None]
        if new:
            world_base = pin.SE3(R_b, p_b)
            for a, (_, R_ba, p_ba, _) in zip(active, base_anchor, strict=True):
                if a.world is None:
                    a.place(world_base * pin.SE3(R_ba, p_ba))
        v_base = self._base_velocity(active, base_anchor, gyro, R_b, p_b, t)
        self._previous = (t, R_b, p_b)
        q_full = np.empty(robot.nq)
        q_full[:3] = p_b
        q_full[3:7] = (x, y, z, w) if w >= 0.0 else (-x, -y, -z, -w)
        q_full[7:] = qj
        v_full = np.empty(robot.nv)
        v_full[:6] = v_base
        v_full[6:] = qd
        return EstimatedState(float(t), q_full, v_full)

    def _base_velocity(self, active, base_anchor, gyro, R_b, p_b, t) -> np.ndarray:
        if self.base_velocity_source == "finite_difference":
            if self._previous is None or not t > self._previous[0]:
                return np.zeros(6)
            t0, R0, p0 = self._previous
            return pin.log6(pin.SE3(R0, p0).actInv(pin.SE3(R_b, p_b))).vector / (t - t0)
        # anchor a at rest in the world: Ad(aTb) nu + V_a(qd) = 0, V_a the anchor twist that the
        # joints alone give (local frame), so nu = -Ad(bTa) V_a; averaged over the anchors
        data = self._data
        nu = np.zeros(6)
        if self.base_velocity_source == "gyro":
            omega = self._R_bi @ gyro
            if not self._imu_on_base:  # less the IMU link's rotation relative to the base
                j = self._imu_joint
                omega = omega - data.oMi[j].rotation @ data.v[j].angular
            for a, (R_bj, _, p_ba, _) in zip(active, base_anchor, strict=True):
                # base-frame velocity of the anchor point: lin + omega x p + R_bj v_j(p_ja) = 0
                vj = data.v[a.joint_id]
                v_point = vj.linear + _cross(vj.angular, a.p_ja)
                nu[:3] -= _cross(omega, p_ba) + R_bj @ v_point
            nu[3:] = omega * len(active)
        else:
            # the anchor is rigid on its joint, Ad(bTa) Ad(aTj) = Ad(bTj): nu = -Ad(bTj) V_j
            # (self._data has the base at the origin: bTj is its oMi[j]; one C++ action)
            for a in active:
                nu -= data.oMi[a.joint_id].act(data.v[a.joint_id]).vector
        return nu / len(active)
