r"""Distance of two body-fixed points and its derivatives, from Pinocchio's joint kinematics."""

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from controller_pkg.collision.drift import DELTA_FLOOR
from controller_pkg.collision.pair_distance import PairDistance
from controller_pkg.collision.vectors import cross
from controller_pkg.fast_init import fast_init

if TYPE_CHECKING:
    from controller_pkg.collision.collision_pair import CollisionPair


@fast_init
@dataclass(frozen=True)
class PairKinematics:
    """Distance of two body-fixed points and its derivatives (see :mod:`controller_pkg.collision`).

    Attributes:
        delta: signed distance in [m].
        normal: unit vector from point 1 to point 2 (flipped when delta < 0), shape (3,).
        rate: delta-dot in [m/s].
        J: Jacobian of delta-dot w.r.t. v, shape (nv,).
        drift: delta-ddot at vdot = 0 in [m/s^2].
    """

    delta: float
    normal: np.ndarray
    rate: float
    J: np.ndarray
    drift: float


def point_pair_kinematics(
    model: pin.Model, data: pin.Data, point1: tuple[int, np.ndarray],
    point2: tuple[int, np.ndarray], *, normal: np.ndarray | None = None,
) -> PairKinematics:
    r"""Signed distance between two body-fixed points along ``normal``, with its derivatives.

    ``data`` must hold joint placements, velocities, accelerations at vdot = 0 (``data.a``) and
    joint Jacobians (see :func:`controller_pkg.kinematics.update_kinematics`).

    .. math:: \delta = n^T (p_2 - p_1), \quad
        \ddot\delta = J \dot v + n^T (a_2 - a_1) + \|(I - n n^T)(\dot p_2 - \dot p_1)\|^2 / \delta

    Args:
        model: Pinocchio model.
        data: Pinocchio data at the current state.
        point1: (joint id, position in that joint's frame in [m], shape (3,)) of point 1.
        point2: the same for point 2.
        normal: unit direction, +-(p2 - p1)/|p2 - p1| (the sign gives delta's sign); by default
            (p2 - p1)/|p2 - p1|, so delta >= 0.

    Returns:
        PairKinematics (J of shape (nv,)).
    """
    p, v, a, J = [], [], [], []
    for joint, r in (point1, point2):
        M = data.oMi[joint]
        R = M.rotation
        arm = R @ r
        vel, acc = data.v[joint], data.a[joint]
        w = R @ vel.angular
        v_o = R @ vel.linear
        # classical acceleration of the joint origin, then of the body-fixed point
        a_o = R @ acc.linear + cross(w, v_o)
        alpha = R @ acc.angular
        p.append(M.translation + arm)
        v.append(v_o + cross(w, arm))
        a.append(a_o + cross(alpha, arm) + cross(w, cross(w, arm)))
        Jj = pin.getJointJacobian(model, data, joint, pin.LOCAL_WORLD_ALIGNED)
        J.append(Jj[:3] - pin.skew(arm) @ Jj[3:])
    diff = p[1] - p[0]
    if normal is None:
        norm = np.linalg.norm(diff)
        normal = diff / norm if norm > 1e-12 else np.array([0.0, 0.0, 1.0])
    delta = float(normal @ diff)
    vrel, arel = v[1] - v[0], a[1] - a[0]
    rate = float(normal @ vrel)
    tangential = vrel - normal * rate
    denom = max(abs(delta), DELTA_FLOOR) * (1.0 if delta >= 0.0 else -1.0)
    drift = float(normal @ arel + tangential @ tangential / denom)
    return PairKinematics(delta, normal, rate, normal @ (J[1] - J[0]), drift)


def pair_kinematics(
    model: pin.Model, data: pin.Data, pair: "CollisionPair"
) -> tuple[PairKinematics, PairDistance]:
    """Distance query of ``pair``, then the witness-point kinematics of the module's equation.

    Returns:
        (PairKinematics, whose delta is the engine's signed distance up to rounding, the
        PairDistance).
    """
    dist = pair.distance(data)
    r1 = data.oMi[pair.body1.joint_id].actInv(dist.p1)
    r2 = data.oMi[pair.body2.joint_id].actInv(dist.p2)
    kin = point_pair_kinematics(
        model, data, (pair.body1.joint_id, r1), (pair.body2.joint_id, r2), normal=dist.normal
    )
    return kin, dist
