r"""Drift of the pair distance (delta-ddot at vdot = 0): the models ``drift=`` selects.

* ``"witness"`` (default). Take c_i fixed in body i, at p_i at this instant. While the closest
  features (vertex, edge, face) stay the same, :math:`\delta = n^T (c_2 - c_1)` holds along the
  motion (for a vertex-face pair n is the face normal, for edge-edge the common normal, for
  vertex-vertex (c2 - c1)/|c2 - c1|). Differentiating twice, with :math:`n^T \dot n = 0` and
  :math:`c_2 - c_1 = \delta n`, gives for every feature pair

  .. math:: \ddot\delta = n^T (a_2 - a_1) + 2 \dot n^T (v_2 - v_1) - \delta \|\dot n\|^2

  (a_i: classical accelerations of the body-fixed points at vdot = 0). It is exact, but needs
  the normal's rate. The engines do not report the features, so n-dot is measured: one more
  distance query with body 2's placement moved along the relative twist by eps seconds (no
  forward kinematics), n-dot = (n(eps) - n)/eps + w_1 x n, eps making body 2's witness point
  move NORMAL_STEP = 1 um. Its error is O(NORMAL_STEP / delta) relative (1e-6 m/s^2 on the
  test states), except when the closest features change within that micrometre (the
  distance's second derivative jumps there; the forward difference takes the side the motion
  goes to). About one query more than ``"points"``.
  mc_rtc uses the same terms with n^T (a_2 - a_1) + n-dot^T (v_2 - v_1), n-dot the difference of
  the normals of two control cycles: one period late, and missing the factor 2 and the
  -delta |n-dot|^2 term (for a body rotating by w over a face through the witness point it
  gives 0 instead of -delta w^2).
* ``"points"``: the two points fixed in their bodies, n = (c2 - c1)/|c2 - c1|, i.e. the formula
  above with the vertex-vertex normal rate :math:`\dot n = (I - n n^T)(v_2 - v_1)/\delta`:
  :math:`n^T (a_2 - a_1) + \|(I - n n^T)(v_2 - v_1)\|^2 / \delta`. No extra query, but wrong for
  vertex-face and edge-edge features, the usual ones on hulls: it adds |tangential velocity|^2
  / delta where the face holds the normal (0.2 m/s^2 median error, up to 5 m/s^2, on arms-in
  states of JVRC-1 at 1 rad/s joint speeds).
* ``"numeric"``: central difference of delta-dot with full forward kinematics (reference;
  two forward kinematics and two queries).
"""

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from controller_pkg.collision.vectors import cross

if TYPE_CHECKING:
    from controller_pkg.collision.collision_pair import CollisionPair

#: Ways of computing the distance drift (see the module's docstring).
DRIFT_MODELS = ("witness", "points", "numeric")

#: Smallest |delta| in [m] used as the denominator of the tangential drift term ("points").
DELTA_FLOOR = 1e-3

#: Displacement in [m] of the witness points over the step of the normal's forward difference.
NORMAL_STEP = 1e-6

#: Lever arm in [m] that turns a body's angular speed into a displacement, to size that step.
ROTATION_ARM = 0.1


def pair_rate(model: pin.Model, scratch: pin.Data, pair: "CollisionPair", q, v) -> float:
    """delta-dot at (q, v), from scratch: forward kinematics into ``scratch`` and a query."""
    pin.forwardKinematics(model, scratch, q, v)
    dist = pair.distance(scratch)
    vel = []
    for body, pw in ((pair.body1, dist.p1), (pair.body2, dist.p2)):
        M = scratch.oMi[body.joint_id]
        tw = scratch.v[body.joint_id]
        vel.append(M.rotation @ (tw.linear + cross(tw.angular, M.actInv(pw))))
    return float(dist.normal @ (vel[1] - vel[0]))


def numeric_drift(
    model: pin.Model, scratch: pin.Data, pair: "CollisionPair", q: np.ndarray, v: np.ndarray, *,
    step: float = 1e-5,
) -> float:
    r"""delta-ddot at vdot = 0 by a central difference of delta-dot along v (exact to O(step^2)).

    Unlike the witness-point model, it accounts for the witness points sliding on the hulls
    (vertex-face, edge-edge features); it is wrong only when the closest features change within
    the step. Costs two forward kinematics and two distance queries.

    .. math:: \ddot\delta|_{\dot v=0} \approx
        \frac{\dot\delta(q \oplus \epsilon v, v) - \dot\delta(q \ominus \epsilon v, v)}{2\epsilon}

    Args:
        model: Pinocchio model.
        scratch: a Pinocchio data of ``model`` used as workspace.
        pair: the body pair.
        q: configuration, shape (nq,).
        v: velocity, shape (nv,).
        step: displacement ``epsilon |v|`` of the difference, in [rad] or [m].
    """
    speed = float(np.linalg.norm(v))
    if speed < 1e-12:
        return 0.0
    eps = step / speed
    last = pair._last_normal
    up = pair_rate(model, scratch, pair, pin.integrate(model, q, eps * v), v)
    down = pair_rate(model, scratch, pair, pin.integrate(model, q, -eps * v), v)
    pair._last_normal = last
    return (up - down) / (2.0 * eps)
