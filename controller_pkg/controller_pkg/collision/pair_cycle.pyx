# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
"""One pair at one kinematics state: the query, the Jacobian row and the drift terms, batched.

Native (Cython): the 3-vector arithmetic of each pair runs on C doubles, in the order of the
formulas below (the build turns off fused multiply-adds, so each figure rounds as plain
double arithmetic does); coal and Pinocchio are called through their Python bindings.
"""

from libc.math cimport sqrt

import numpy as np

from controller_pkg.collision.drift import (
    DELTA_FLOOR,
    DRIFT_MODELS,
    NORMAL_STEP,
    ROTATION_ARM,
    numeric_drift,
)
from controller_pkg.collision.pair_distance import PairDistance
from controller_pkg.collision.pair_kinematics import PairKinematics

cdef double _DELTA_FLOOR = DELTA_FLOOR
cdef double _NORMAL_STEP = NORMAL_STEP
cdef double _ROTATION_ARM2 = ROTATION_ARM ** 2


cdef inline void _cross(const double* a, const double* b, double* out) noexcept nogil:
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


cdef inline double _dot(const double* a, const double* b) noexcept nogil:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


cdef inline double _max(double a, double b) noexcept nogil:
    return b if b > a else a  # Python's max(a, b)


cdef inline double _sign(double d) noexcept nogil:
    return 1.0 if d >= 0.0 else -1.0


def pairs_kinematics(pairs, model, kin, str drift="witness"):
    """:meth:`CollisionPair.kinematics` of several pairs, computed together.

    The pairs not cached at ``kin.stamp`` share one batch of numpy products.

    Returns:
        list of (PairKinematics, PairDistance), one per pair.
    """
    cdef PairCycle c
    return [(c.result(drift, kin), c.dist) for c in _cycles(pairs, model, kin)]


def pairs_rows(pairs, model, kin, str drift, double[:, ::1] J, double[::1] value,
               double[::1] rate, double[::1] drift_out):
    """The pairs' rows at ``kin`` written into J (m, nv), value, rate and drift (m,).

    What :func:`pairs_kinematics` gives (the distance, its rate, the Jacobian row and the
    ``drift`` model's drift of each pair), without its objects.

    Returns:
        list of PairDistance, one per pair.
    """
    cdef PairCycle c
    cdef Py_ssize_t k = 0, j, nv = J.shape[1]
    cdef const double[:] row
    dists = []
    for c in _cycles(pairs, model, kin):
        row = c.J
        for j in range(nv):
            J[k, j] = row[j]
        value[k], rate[k], drift_out[k] = c.delta, c.rate, c.drift(drift, kin)
        dists.append(c.dist)
        k += 1
    return dists


cdef list _cycles(pairs, model, kin):
    """The pairs' PairCycle at ``kin``, computed for those not cached at its stamp."""
    stamp = kin.stamp
    stale = [p for p in pairs if stamp == 0 or p._cache[0] != stamp]
    if stale:
        for pair, cycle in zip(stale, _pair_cycles(stale, model, kin.data, kin.v), strict=True):
            pair._cache = (stamp, cycle)
    return [p._cache[1] for p in pairs]


def _pair_cycles(list pairs, model, data, v):
    """The world twists and accelerations of all pairs at once, each query, then the rows."""
    masks = _stacked_masks(pairs, model)
    vm = (masks * v).T
    # world spatial velocities [v_O; w] (v_O: velocity of the body point at the world origin)
    # and accelerations at vdot = 0 of the joints: J v and J-dot v restricted to each joint's
    # support; columns [body 2, body 1] of each pair
    cdef double[:, :] V = data.J @ vm
    cdef double[:, :] A = data.dJ @ vm
    n_rows = 2 * len(pairs)
    W_array = np.empty((n_rows, 6))  # rows [n, x_2 x n], [n, x_1 x n] per pair
    cdef double[:, ::1] W = W_array
    cycles = []
    cdef Py_ssize_t k
    for k in range(len(pairs)):
        cycles.append(PairCycle(pairs[k], data, V, A, 2 * k + 1, 2 * k, W))
    G = W_array @ data.J
    G *= masks
    rows = G[0::2] - G[1::2]
    cdef PairCycle c
    for k in range(len(pairs)):
        c = cycles[k]
        c.J = rows[k]
    return cycles


def _stacked_masks(list pairs, model):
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


cdef class PairCycle:
    """One pair at one kinematics state: the distance query, the Jacobian row and the drift.

    Built from the joints' world twists and accelerations at vdot = 0 (``[v_O; w]`` columns of
    ``V`` and ``A``; columns ``c1`` and ``c2`` for bodies 1 and 2), it holds the rate and
    n^T (a_2 - a_1) of the witness points fixed in their bodies, and writes the pair's rows
    ``[n, x_2 x n]``, ``[n, x_1 x n]`` (the wrenches whose projection on the joints' world
    Jacobians give the rate's Jacobian row) into ``W[c2]``, ``W[c1]``.
    """

    cdef public object pair, frames, dist, J
    cdef dict _results
    cdef double delta, rate, n_acc, _witness
    cdef bint _has_witness
    cdef double x1[3]
    cdef double x2[3]
    cdef double n[3]
    cdef double dv[3]
    cdef double vo1[3]
    cdef double w1[3]
    cdef double vo2[3]
    cdef double w2[3]

    def __init__(self, pair, data, const double[:, :] V, const double[:, :] A,
                 Py_ssize_t c1, Py_ssize_t c2, double[:, ::1] W):
        cdef double pn1[3]
        cdef double pn2[3]
        cdef double vp1[3]
        cdef double vp2[3]
        cdef double tmp[3]
        cdef double a1[6]
        cdef double a2[6]
        cdef double cw1[3]
        cdef double cw2[3]
        cdef double dx, dy, dz, norm, k, d
        cdef const double[:] q1
        cdef const double[:] q2
        cdef int i
        self.pair = pair
        self.frames = R1, t1, R2, t2 = pair._world_frames(data)
        query = pair.query
        query.set_pose1(R1, t1)
        query.set_pose2(R2, t2)
        pair._posed = self
        d_obj, p1, p2 = query.query()
        d = d_obj
        q1, q2 = p1, p2
        for i in range(3):
            self.x1[i], self.x2[i] = q1[i], q2[i]
            self.vo1[i], self.w1[i] = V[i, c1], V[i + 3, c1]
            self.vo2[i], self.w2[i] = V[i, c2], V[i + 3, c2]
        for i in range(6):
            a1[i], a2[i] = A[i, c1], A[i, c2]
        dx, dy, dz = self.x2[0] - self.x1[0], self.x2[1] - self.x1[1], self.x2[2] - self.x1[2]
        norm = sqrt(dx * dx + dy * dy + dz * dz)
        if norm > 1e-9:
            k = _sign(d) / norm
            self.n[0], self.n[1], self.n[2] = dx * k, dy * k, dz * k
            normal = pair._last_normal = np.array((self.n[0], self.n[1], self.n[2]))
        else:  # touching: the witness points coincide, keep the last direction
            normal = pair._last_normal
            for i in range(3):
                self.n[i] = normal[i]
        self.delta = d
        _cross(self.x1, self.n, pn1)
        _cross(self.x2, self.n, pn2)
        self.dist = PairDistance(d, p1, p2, normal)
        self._results = {}
        self._has_witness = False
        _cross(self.w1, self.x1, tmp)
        for i in range(3):
            vp1[i] = self.vo1[i] + tmp[i]
        _cross(self.w2, self.x2, tmp)
        for i in range(3):
            vp2[i] = self.vo2[i] + tmp[i]
            self.dv[i] = vp2[i] - vp1[i]
        self.rate = _dot(self.n, self.dv)
        # n^T (a_2 - a_1), classical accelerations of the witness points fixed in their bodies
        _cross(self.w2, vp2, cw2)
        _cross(self.w1, vp1, cw1)
        self.n_acc = (_dot(self.n, a2) + _dot(pn2, &a2[3]) + _dot(self.n, cw2)
                      - _dot(self.n, a1) - _dot(pn1, &a1[3]) - _dot(self.n, cw1))
        for i in range(3):
            W[c2, i], W[c2, i + 3] = self.n[i], pn2[i]
            W[c1, i], W[c1, i + 3] = self.n[i], pn1[i]

    def result(self, str drift, kin):
        """The PairKinematics with the ``drift`` model's drift (computed once)."""
        res = self._results.get(drift)
        if res is None:
            res = self._results[drift] = PairKinematics(
                self.delta, self.dist.normal, self.rate, self.J, self.drift(drift, kin)
            )
        return res

    cpdef double drift(self, str drift, kin) except? -1e300:
        """The ``drift`` model's drift in [m/s^2] (computed once)."""
        cdef double tx, ty, tz, d, denom, value
        if drift == "witness":
            if not self._has_witness:
                self._witness = self.n_acc + self._normal_terms()
                self._has_witness = True
            return self._witness
        if drift == "points":
            tx = self.dv[0] - self.n[0] * self.rate
            ty = self.dv[1] - self.n[1] * self.rate
            tz = self.dv[2] - self.n[2] * self.rate
            d = self.delta
            denom = _max(abs(d), _DELTA_FLOOR) * _sign(d)
            return self.n_acc + (tx * tx + ty * ty + tz * tz) / denom
        if drift == "numeric":
            cached = self._results.get("numeric drift")
            if cached is None:
                pair = self.pair
                if getattr(pair, "_scratch_model", None) is not pair._model:
                    pair._scratch = pair._model.createData()
                    pair._scratch_model = pair._model
                cached = self._results["numeric drift"] = numeric_drift(
                    pair._model, pair._scratch, pair, kin.q, kin.v)
            return cached
        raise ValueError(f"drift model '{drift}' not in {list(DRIFT_MODELS)}")

    cdef double _normal_terms(self) except? -1e300:
        r"""2 n-dot^T (v_2 - v_1) - delta |n-dot|^2, n-dot from one more query a step ahead.

        The normal's rate is that of the normal with body 1 held still and body 2 moved by the
        relative twist (its world twist minus body 1's), plus the rotation of body 1:
        :math:`\dot n = (n(\epsilon) - n) / \epsilon + \omega_1 \times n`. Only body 2's
        placement is moved (no forward kinematics); eps is sized so that the witness point of
        body 2 moves by NORMAL_STEP relative to body 1.
        """
        cdef double nd[3]
        cdef double vo[3]
        cdef double w[3]
        cdef double vrel[3]
        cdef double tmp[3]
        cdef double r[3][3]  # the columns of R2
        cdef double tt[3]
        cdef double speed, eps, d, dx, dy, dz, norm, k, inv, limit, along, s
        cdef int i, j
        cdef const double[:, :] Rm
        cdef const double[:] tm
        cdef double[:, ::1] Ro
        cdef double[::1] to
        cdef double* n = self.n
        _cross(self.w1, n, nd)
        for i in range(3):
            vo[i] = self.vo2[i] - self.vo1[i]
            w[i] = self.w2[i] - self.w1[i]
        _cross(w, self.x2, tmp)
        for i in range(3):
            vrel[i] = vo[i] + tmp[i]
        speed = _max(_dot(vrel, vrel), _dot(w, w) * _ROTATION_ARM2)
        pair = self.pair
        if speed > 1e-18:
            eps = _NORMAL_STEP / sqrt(speed)
            R1, t1, R2, t2 = self.frames
            query = pair.query
            if pair._posed is not self:
                query.set_pose1(R1, t1)
            pair._posed = None
            # R' = (I + eps [w]x) R: first order, its O(eps^2) non-orthogonality moves the
            # normal by O(eps^2), i.e. n-dot by O(eps), as the forward difference itself
            R_view = np.asarray(R2, dtype=float)
            t_view = np.asarray(t2, dtype=float)
            moved_R, moved_t = np.empty((3, 3)), np.empty(3)
            Rm, tm, Ro, to = R_view, t_view, moved_R, moved_t
            for j in range(3):
                for i in range(3):
                    r[j][i] = Rm[i, j]
                tt[j] = tm[j]
            for j in range(3):
                _cross(w, r[j], tmp)
                for i in range(3):
                    Ro[i, j] = r[j][i] + eps * tmp[i]
            _cross(w, tt, tmp)
            for i in range(3):
                to[i] = tt[i] + (vo[i] + tmp[i]) * eps
            query.set_pose2(moved_R, moved_t)
            d_obj, p1, p2 = query.query()
            d = d_obj
            y1, y2 = p1.tolist(), p2.tolist()
            dx, dy, dz = y2[0] - y1[0], y2[1] - y1[1], y2[2] - y1[2]
            norm = sqrt(dx * dx + dy * dy + dz * dz)
            if norm > 1e-9 and (d >= 0.0) == (self.delta >= 0.0):
                k = _sign(d) / (norm * eps)
                inv = 1.0 / eps
                nd[0] = nd[0] + dx * k - n[0] * inv
                nd[1] = nd[1] + dy * k - n[1] * inv
                nd[2] = nd[2] + dz * k - n[2] * inv
            # else touching or crossing within the step: keep the rotation of body 1 only
            # A normal can only turn with the bodies or as the witness points slide:
            # |n-dot| <= |w1| + |w2 - w1| + |v_rel| / delta. Faster means the closest features
            # changed inside the step (a jump, not a rate): use the point-to-point rate then.
            limit = 2.0 * (sqrt(_dot(self.w1, self.w1)) + sqrt(_dot(w, w))
                           + sqrt(_dot(vrel, vrel)) / _max(abs(self.delta), 1e-3))
            if _dot(nd, nd) > limit * limit:
                along = _dot(self.dv, n)
                s = 1.0 / _max(abs(self.delta), 1e-3)
                for i in range(3):
                    nd[i] = (self.dv[i] - along * n[i]) * s
        return 2.0 * _dot(nd, self.dv) - self.delta * _dot(nd, nd)
