"""The simulator's true state as time-aligned arrays in Pinocchio's layout."""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controller_pkg.analysis.bag_topics import TopicMessages, stamp_ns
from controller_pkg.analysis.errors import AnalysisError

#: Ground-truth topics of sim_bridge.
BASE_TOPIC = "/sim/ground_truth/base"
JOINTS_TOPIC = "/sim/ground_truth/joints"


@dataclass(frozen=True)
class GroundTruth:
    """True states at the samples where both the base and the joints were recorded.

    Attributes:
        t: sample times (sim time, header stamps) in [s], shape (N,), strictly increasing.
        q: configurations ``[base xyz, quat xyzw, joints]`` (joints in model order),
            shape (N, nq).
        v: velocities ``[base linear, base angular (base frame), joint rates]``, shape (N, nv).
        joint_names: model joint order of ``q[:, 7:]`` and ``v[:, 6:]``.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    joint_names: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of samples."""
        return self.t.size

    def during(self, t_start: float, t_end: float) -> "GroundTruth":
        """The samples stamped in [t_start, t_end] [s] (1 us of tolerance on stamps)."""
        keep = (self.t >= t_start - 1e-6) & (self.t <= t_end + 1e-6)
        return GroundTruth(self.t[keep], self.q[keep], self.v[keep], self.joint_names)


def _first_by_stamp(topic: TopicMessages) -> dict[int, object]:
    """Messages by header stamp, the first one kept (lockstep may republish a state)."""
    out: dict[int, object] = {}
    for msg in topic.messages:
        out.setdefault(stamp_ns(msg), msg)
    return out


def ground_truth_from_messages(
    base: TopicMessages, joints: TopicMessages, joint_names: Sequence[str], source: str = "",
) -> GroundTruth:
    """Align ``/sim/ground_truth/base`` (Odometry) and ``/joints`` (JointState) by stamp.

    Args:
        base: the base topic (pose in the world, twist in the base frame).
        joints: the joints topic (true q, qd; names matched to ``joint_names``).
        joint_names: the model's joint order.
        source: the bag, for error messages.

    Returns:
        GroundTruth over the stamps present on both topics (quaternions normalised).

    Raises:
        AnalysisError: no common stamp, or a model joint absent from the messages.
    """
    b_by, j_by = _first_by_stamp(base), _first_by_stamp(joints)
    stamps = sorted(set(b_by) & set(j_by))
    if not stamps:
        raise AnalysisError(source, f"no common stamp between {BASE_TOPIC} and {JOINTS_TOPIC}")
    joint_names = tuple(joint_names)
    n, N = len(joint_names), len(stamps)
    q = np.empty((N, 7 + n))
    v = np.empty((N, 6 + n))
    names, perm = None, None
    for i, s in enumerate(stamps):
        pose, tw = b_by[s].pose.pose, b_by[s].twist.twist
        p, o = pose.position, pose.orientation
        q[i, :7] = p.x, p.y, p.z, o.x, o.y, o.z, o.w
        v[i, :6] = (tw.linear.x, tw.linear.y, tw.linear.z,
                    tw.angular.x, tw.angular.y, tw.angular.z)
        js = j_by[s]
        if names != tuple(js.name):
            names = tuple(js.name)
            missing = [j for j in joint_names if j not in names]
            if missing:
                raise AnalysisError(source, f"{JOINTS_TOPIC} lacks joints {missing[:5]}")
            index = {nm: k for k, nm in enumerate(names)}
            perm = np.array([index[j] for j in joint_names])
        position, velocity = np.asarray(js.position), np.asarray(js.velocity)
        if velocity.size != len(names):
            raise AnalysisError(source, f"{JOINTS_TOPIC} has no velocity for every joint")
        q[i, 7:] = position[perm]
        v[i, 6:] = velocity[perm]
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    return GroundTruth(np.asarray(stamps, dtype=float) * 1e-9, q, v, joint_names)
