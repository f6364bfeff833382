"""Messages <-> numpy for the controller node. Each check names what was wrong."""

import math

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from constraint_msgs.msg import ConstraintState, ConstraintStateArray, ControllerStatus
from controller_pkg.ros.typed_field_template import ODOMETRY_FIELDS, TypedFieldTemplate


class MessageError(ValueError):
    """A message the controller cannot use; the text names the offending field."""


class JointOrder:
    """Maps a JointState's names onto the model's joint order (cached while names repeat)."""

    def __init__(self, joint_names):
        self.joint_names = tuple(joint_names)
        self._index = {n: i for i, n in enumerate(self.joint_names)}
        self._names = None
        self._perm = None

    def positions(self, msg: JointState) -> np.ndarray:
        """Positions in model order, shape (n,); raises MessageError naming the problem."""
        names = tuple(msg.name)
        if names != self._names:
            missing = [n for n in self.joint_names if n not in names]
            if missing:
                raise MessageError(f"joint_states.name lacks joints {missing[:5]}")
            self._perm = np.array([names.index(n) for n in self.joint_names])
            self._names = names
        if len(msg.position) != len(names):
            raise MessageError(
                f"joint_states.position has {len(msg.position)} values for {len(names)} names"
            )
        q = np.asarray(msg.position, dtype=float)[self._perm]
        if not np.all(np.isfinite(q)):
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(q))[:5]]
            raise MessageError(f"joint_states.position is NaN/Inf for {bad}")
        return q


def imu_reading(quat: np.ndarray, gyro: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(quaternion xyzw (4,), gyro [rad/s] (3,)) of an Imu sample, checked."""
    if not (np.all(np.isfinite(quat)) and np.all(np.isfinite(gyro))):
        raise MessageError("imu.orientation or imu.angular_velocity is NaN/Inf")
    norm = np.linalg.norm(quat)
    if abs(norm - 1.0) > 1e-2:
        raise MessageError(f"imu.orientation is not a unit quaternion (norm {norm:.3f})")
    return quat / norm, gyro


def _f(x) -> float:
    x = float(x)
    return x if math.isfinite(x) else float("nan")


def constraint_states(stamp, states) -> ConstraintStateArray:
    """One ConstraintState per row of every constraint (``name/row`` when several rows)."""
    msg = ConstraintStateArray()
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    out = []
    for s in states:
        many = len(s.row_names) > 1
        for i, row in enumerate(s.row_names):
            out.append(ConstraintState(
                name=f"{s.name}/{row}" if many else s.name, geometry=s.geometry,
                formulation=s.formulation, active=bool(s.active[i]), h=_f(s.h[i]),
                hd=_f(s.hd[i]), bound=_f(s.bound[i]), bound_rate=_f(s.bound_rate[i]),
                kp=_f(s.kp[i]), kv=_f(s.kv[i]), safety_margin=_f(s.h_d[i]),
                relaxation=_f(s.relaxation[i]),
            ))
    msg.states = out
    return msg


QP_STATUS_CODES = {
    "relaxed": ControllerStatus.QP_RELAXED,
    "solved": ControllerStatus.QP_SOLVED,
    "max_iter": ControllerStatus.QP_MAX_ITER,
    "primal_infeasible": ControllerStatus.QP_PRIMAL_INFEASIBLE,
    "dual_infeasible": ControllerStatus.QP_DUAL_INFEASIBLE,
}


def status_code(text: str) -> int:
    """ControllerStatus code of a solver status text."""
    for key, code in QP_STATUS_CODES.items():
        if key in text.lower().replace(" ", "_"):
            return code
    return ControllerStatus.QP_ERROR


class EstimatedBase:
    """The estimated floating base as Odometry bytes: pose in world, twist in the base frame.

    The twist is Pinocchio's (base frame), q[0:7] and v[0:6] of the estimate.
    """

    def __init__(self):
        template = Odometry()
        template.header.frame_id = "world"
        template.child_frame_id = "base_link"
        self._bytes = TypedFieldTemplate(template, ODOMETRY_FIELDS)

    def serialize(self, stamp, q: np.ndarray, v: np.ndarray) -> bytes:
        """CDR bytes of the estimate of the state stamped ``stamp``."""
        return self._bytes.serialize(stamp.sec, stamp.nanosec, np.concatenate((q[:7], v[:6])))
