"""One pair at one kinematics state: the query, the Jacobian row and the drift terms, batched."""

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from controller_pkg.collision.drift import (
    DELTA_FLOOR,
    DRIFT_MODELS,
    NORMAL_STEP,
    ROTATION_ARM,
    numeric_drift,
)
from controller_pkg.collision.pair_distance import PairDistance
from controller_pkg.collision.pair_kinematics import PairKinematics
from controller_pkg.collision.vectors import _add, _cross, _dot, _scale
from controller_pkg.kinematics import KinematicsState

if TYPE_CHECKING:
    from controller_pkg.collision.collision_pair import CollisionPair


def pairs_kinematics(
    pairs: list["CollisionPair"], model: pin.Model, kin: KinematicsState, drift: str = "witness"
) -> list[tuple[PairKinematics, PairDistance]]:
    """:meth:`CollisionPair.kinematics` of several pairs, computed together.

    The pairs not cached at ``kin.stamp`` share one batch of numpy products.
    """
    stamp = kin.stamp
    stale = [p for p in pairs if stamp == 0 or p._cache[0] != stamp]
    if stale:
        for pair, cycle in zip(stale, _pair_cycles(stale, model, kin.data, kin.v), strict=True):
            pair._cache = (stamp, cycle)
    out = []
    for p in pairs:
        cycle = p._cache[1]
        out.append((cycle.result(drift, kin), cycle.dist))
    return out


def _pair_cycles(
    pairs: list["CollisionPair"], model: pin.Model, data: pin.Data, v: np.ndarray
) -> list["PairCycle"]:
    """The world twists and accelerations of all pairs at once, each query, then the rows."""
    masks = _stacked_masks(pairs, model)
    vm = (masks * v).T
    # world spatial velocities [v_O; w] (v_O: velocity of the body point at the world origin)
    # and accelerations at vdot = 0 of the joints: J v and J-dot v restricted to each joint's
    # support; rows [body 2, body 1] of each pair
    V = (data.J @ vm).T.tolist()
    A = (data.dJ @ vm).T.tolist()
    cycles, W = [], []
    for k, pair in enumerate(pairs):
        c = PairCycle(pair, data, V[2 * k + 1], V[2 * k], A[2 * k + 1], A[2 * k])
        cycles.append(c)
        W.append(c.n + c.pn2)
        W.append(c.n + c.pn1)
    G = np.array(W) @ data.J
    G *= masks
    rows = G[0::2] - G[1::2]
    for c, row in zip(cycles, rows, strict=True):
        c.J = row
    return cycles


def _stacked_masks(pairs: list["CollisionPair"], model: pin.Model) -> np.ndarray:
    """The pairs' column masks stacked (rows [body 2, body 1] per pair), kept by the first pair.

    A constraint queries the same pairs every cycle: the stack is built once per pair list.
    """
    first, key = pairs[0], tuple(pairs)
    cached = getattr(first, "_stack", None)
    if cached is None or cached[0] is not model or cached[1] != key:  # pairs: by identity
        masks = first._masks(model) if len(pairs) == 1 else np.vstack(
            [p._masks(model) for p in pairs])
        cached = first._stack = (model, key, masks)
    return cached[2]


class PairCycle:
    """One pair at one kinematics state: the distance query, the Jacobian row and the drift.

    Built from the joints' world twists V_i and accelerations A_i at vdot = 0 ([v_O; w] lists
    of 6), it holds the rate and n^T (a_2 - a_1) of the witness points fixed in their bodies.
    Plain floats and 3-lists: numpy costs more than the arithmetic at size 3.
    """

    __slots__ = ("pair", "frames", "x1", "x2", "n", "delta", "pn1", "pn2", "dist", "dv",
                 "rate", "n_acc", "twists", "J", "_results")

    def __init__(self, pair: "CollisionPair", data: pin.Data, V1, V2, A1, A2):
        self.pair = pair
        self.frames = R1, t1, R2, t2 = pair._world_frames(data)
        query = pair.query
        query.set_pose1(R1, t1)
        query.set_pose2(R2, t2)
        pair._posed = self
        d, p1, p2 = query.query()
        self.x1, self.x2 = x1, x2 = p1.tolist(), p2.tolist()
        dx, dy, dz = x2[0] - x1[0], x2[1] - x1[1], x2[2] - x1[2]
        norm = math.sqrt(dx * dx + dy * dy + dz * dz)
        if norm > 1e-9:
            k = (1.0 if d >= 0.0 else -1.0) / norm
            n = [dx * k, dy * k, dz * k]
            normal = pair._last_normal = np.array(n)
        else:  # touching: the witness points coincide, keep the last direction
            normal = pair._last_normal
            n = normal.tolist()
        self.n, self.delta = n, float(d)
        self.pn1, self.pn2 = pn1, pn2 = _cross(x1, n), _cross(x2, n)
        self.dist = PairDistance(float(d), p1, p2, normal)
        self._results: dict[str, PairKinematics] = {}
        vo1, w1, vo2, w2 = V1[:3], V1[3:], V2[:3], V2[3:]
        vp1, vp2 = _add(vo1, _cross(w1, x1)), _add(vo2, _cross(w2, x2))
        self.dv = dv = [vp2[0] - vp1[0], vp2[1] - vp1[1], vp2[2] - vp1[2]]
        self.rate = _dot(n, dv)
        # n^T (a_2 - a_1), classical accelerations of the witness points fixed in their bodies
        self.n_acc = (_dot(n, A2[:3]) + _dot(pn2, A2[3:]) + _dot(n, _cross(w2, vp2))
                      - _dot(n, A1[:3]) - _dot(pn1, A1[3:]) - _dot(n, _cross(w1, vp1)))
        self.twists = vo1, w1, vo2, w2

    def result(self, drift: str, kin: KinematicsState) -> PairKinematics:
        """The PairKinematics with the ``drift`` model's drift (computed once)."""
        res = self._results.get(drift)
        if res is None:
            if drift == "witness":
                value = self.n_acc + self._normal_terms()
            elif drift == "points":
                n, dv, rate = self.n, self.dv, self.rate
                tx, ty, tz = dv[0] - n[0] * rate, dv[1] - n[1] * rate, dv[2] - n[2] * rate
                d = self.delta
                denom = max(abs(d), DELTA_FLOOR) * (1.0 if d >= 0.0 else -1.0)
                value = self.n_acc + (tx * tx + ty * ty + tz * tz) / denom
            elif drift == "numeric":
                pair = self.pair
                if getattr(pair, "_scratch_model", None) is not pair._model:
                    pair._scratch = pair._model.createData()
                    pair._scratch_model = pair._model
                value = numeric_drift(pair._model, pair._scratch, pair, kin.q, kin.v)
            else:
                raise ValueError(f"drift model '{drift}' not in {list(DRIFT_MODELS)}")
            res = self._results[drift] = PairKinematics(
                self.delta, self.dist.normal, self.rate, self.J, value
            )
        return res

    def _normal_terms(self) -> float:
        r"""2 n-dot^T (v_2 - v_1) - delta |n-dot|^2, n-dot from one more query a step ahead.

        The normal's rate is that of the normal with body 1 held still and body 2 moved by the
        relative twist (its world twist minus body 1's), plus the rotation of body 1:
        :math:`\dot n = (n(\epsilon) - n) / \epsilon + \omega_1 \times n`. Only body 2's
        placement is moved (no forward kinematics); eps is sized so that the witness point of
        body 2 moves by NORMAL_STEP relative to body 1.
        """
        vo1, w1, vo2, w2 = self.twists
        n = self.n
        nd = _cross(w1, n)
        vo = [vo2[0] - vo1[0], vo2[1] - vo1[1], vo2[2] - vo1[2]]
        w = [w2[0] - w1[0], w2[1] - w1[1], w2[2] - w1[2]]
        vrel = _add(vo, _cross(w, self.x2))
        speed = max(_dot(vrel, vrel), _dot(w, w) * ROTATION_ARM**2)
        pair = self.pair
        if speed > 1e-18:
            eps = NORMAL_STEP / math.sqrt(speed)
            R1, t1, R2, t2 = self.frames
            query = pair.query
            if pair._posed is not self:
                query.set_pose1(R1, t1)
            pair._posed = None
            # R' = (I + eps [w]x) R: first order, its O(eps^2) non-orthogonality moves the
            # normal by O(eps^2), i.e. n-dot by O(eps), as the forward difference itself
            r0, r1, r2 = R2.T.tolist()  # columns
            t2 = t2.tolist()
            c0, c1, c2 = _cross(w, r0), _cross(w, r1), _cross(w, r2)
            query.set_pose2(np.array((
                (r0[0] + eps * c0[0], r1[0] + eps * c1[0], r2[0] + eps * c2[0]),
                (r0[1] + eps * c0[1], r1[1] + eps * c1[1], r2[1] + eps * c2[1]),
                (r0[2] + eps * c0[2], r1[2] + eps * c1[2], r2[2] + eps * c2[2]))),
                np.array(_add(t2, _scale(_add(vo, _cross(w, t2)), eps))))
            d, p1, p2 = query.query()
            y1, y2 = p1.tolist(), p2.tolist()
            dx, dy, dz = y2[0] - y1[0], y2[1] - y1[1], y2[2] - y1[2]
            norm = math.sqrt(dx * dx + dy * dy + dz * dz)
            if norm > 1e-9 and (d >= 0.0) == (self.delta >= 0.0):
                k = (1.0 if d >= 0.0 else -1.0) / (norm * eps)
                inv = 1.0 / eps
                nd = [nd[0] + dx * k - n[0] * inv, nd[1] + dy * k - n[1] * inv,
                      nd[2] + dz * k - n[2] * inv]
            # else touching or crossing within the step: keep the rotation of body 1 only
            # A normal can only turn with the bodies or as the witness points slide:
            # |n-dot| <= |w1| + |w2 - w1| + |v_rel| / delta. Faster means the closest features
            # changed inside the step (a jump, not a rate): use the point-to-point rate then.
            limit = 2.0 * (math.sqrt(_dot(w1, w1)) + math.sqrt(_dot(w, w))
                           + math.sqrt(_dot(vrel, vrel)) / max(abs(self.delta), 1e-3))
            if _dot(nd, nd) > limit * limit:
                dv = self.dv
                along = _dot(dv, n)
                nd = _scale([dv[0] - along * n[0], dv[1] - along * n[1], dv[2] - along * n[2]],
                            1.0 / max(abs(self.delta), 1e-3))
        return 2.0 * _dot(nd, self.dv) - self.delta * _dot(nd, nd)
