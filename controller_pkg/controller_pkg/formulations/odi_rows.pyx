# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
r"""The rows of the nonlinear ODI of latched gains (eqs. 28-29), one cycle: native (Cython).

.. math:: K_p = K_{p,0} [1 + \varphi_p d], \quad K_v = K_{v,0} [1 + \varphi_v d], \quad
    \text{lower} = -K_v \dot h - K_p h - \text{drift} \ (-\infty \text{ where inactive})

with d the depth below the margin. One loop over the rows on C doubles, each figure in the
order of the formula (the build turns off fused multiply-adds, so it rounds as NumPy's
element-wise operations do).

:func:`adaptive_cycle` is the per-cycle pass of :class:`AdaptiveGains`: which rows are inside
its activation region given the latched arrays (the binding entry included), the gains of the
rows that latch (the entry's or eq. 27's), and the rows. What a latch reads (the bound
events, the approach they impose) is decided in ``adaptive_gains.py``.
"""

from libc.math cimport INFINITY, sqrt

import numpy as np

#: :func:`adaptive_cycle`'s status bits: the row latched this cycle (it entered, its bound
#: moved, or it caught up with a bound that moved into it) ...
NEW = 1
#: ... it is inside by the margin or its hysteresis (not by the budget's early rule alone)
MARGIN = 2


cdef inline void _odi_row(Py_ssize_t i, const double[:] kp0, const double[:] kv0,
                          double phi_p, double phi_v, double depth, const double[:] h,
                          const double[:] hd, const double[:] drift, bint active,
                          double[::1] kp, double[::1] kv, double[::1] lower) noexcept nogil:
    kp[i] = kp0[i] * (1.0 + phi_p * depth)
    kv[i] = kv0[i] * (1.0 + phi_v * depth)
    lower[i] = -kv[i] * hd[i] - kp[i] * h[i] - drift[i] if active else -INFINITY


cdef tuple _odi_rows(const double[:] kp0, const double[:] kv0, double phi_p, double phi_v,
                     const double[:] depth, const double[:] h, const double[:] hd,
                     const double[:] drift, const unsigned char[:] active):
    cdef Py_ssize_t i, m = h.shape[0]
    kp_out, kv_out, lower_out = np.empty(m), np.empty(m), np.empty(m)
    cdef double[::1] kp = kp_out
    cdef double[::1] kv = kv_out
    cdef double[::1] lower = lower_out
    for i in range(m):
        _odi_row(i, kp0, kv0, phi_p, phi_v, depth[i], h, hd, drift, active[i], kp, kv, lower)
    return kp_out, kv_out, lower_out


def nonlinear_odi_rows(const double[:] kp0, const double[:] kv0, double phi_p, double phi_v,
                       const double[:] depth, const double[:] h, const double[:] hd,
                       const double[:] drift, const unsigned char[:] active):
    """(Kp [1/s^2], Kv [1/s], lower) of the rows, each a new array of shape (m,).

    Args:
        kp0: latched stiffness per row in [1/s^2], shape (m,).
        kv0: latched damping per row in [1/s], shape (m,).
        phi_p: spring density in [1/unit].
        phi_v: damper density in [1/unit].
        depth: depth below the margin, >= 0, shape (m,).
        h: constraint values, shape (m,).
        hd: their rates, shape (m,).
        drift: the rows' drift, shape (m,).
        active: 1 where the row is enforced (``bool_array.view(np.uint8)``), shape (m,).
    """
    return _odi_rows(kp0, kv0, phi_p, phi_v, depth, h, hd, drift, active)


cdef inline double _np_max(double a, double b) noexcept nogil:
    """np.maximum: NaN wins."""
    if a != a or b != b:
        return a + b
    return a if a >= b else b


cdef inline double _np_min(double a, double b) noexcept nogil:
    """np.minimum: NaN wins."""
    if a != a or b != b:
        return a + b
    return a if a <= b else b


cdef inline void _eq27(double h0, double hd0, double h_d, double xi, double s,
                       double rate_min, double rate_max, double a_max, double f_p, double f_v,
                       double* kp, double* kv) noexcept nogil:
    """:func:`activation_gains` of one row (its docstring has the equations), into kp, kv."""
    cdef double reach = abs(hd0) / rate_max  # travel within one sampling pole: "on the bound"
    cdef bint regular = h0 > -reach
    cdef double h_eff = _np_max(h0, reach)
    cdef double r, A, B, C, den
    if regular:
        r = _np_max(-(hd0 / (h_eff if h_eff > 0.0 else 1.0)), rate_min)
    else:
        r = _np_max(_np_max(-hd0, 0.0) / h_d, rate_min)
    r = _np_min(r, rate_max)
    A, B = f_p * (1.0 - s) * h0, -2.0 * f_v * hd0  # a(r) (1 + s) = B r - A r^2
    if B * r - A * r * r > a_max * (1.0 + s):  # the rule's gains ask too much
        C = a_max * (1.0 + s)
        den = B + sqrt(_np_max(B * B - 4.0 * A * C, 0.0))
        r = 2.0 * C / den if den > 0.0 else 0.0
    kv[0] = 2.0 * r / (1.0 + s)
    kp[0] = (kv[0] / (2.0 * xi)) * (kv[0] / (2.0 * xi))


def eq27_gains(const double[:] h0, const double[:] hd0, double h_d, double xi,
               double rate_min, double rate_max, const double[:] a_max, const double[:] f_p,
               const double[:] f_v):
    """(Kp, Kv) of :func:`activation_gains` on rows of shape (k,) (every argument per row)."""
    cdef Py_ssize_t i, k = h0.shape[0]
    kp_out, kv_out = np.empty(k), np.empty(k)
    cdef double[::1] kp = kp_out
    cdef double[::1] kv = kv_out
    cdef double s = sqrt(1.0 - xi ** -2)
    for i in range(k):
        _eq27(h0[i], hd0[i], h_d, xi, s, rate_min, rate_max, a_max[i], f_p[i], f_v[i],
              &kp[i], &kv[i])
    return kp_out, kv_out


cdef inline void _entry(double v, double h_d, double rate_min, double rate_max, double a_max,
                        double* kp, double* kv) noexcept nogil:
    """:func:`entry_gains` of one row approaching at ``v`` > 0, into kp, kv."""
    cdef double r = _np_min(_np_min(_np_max(v / h_d, rate_min), rate_max), 2.0 * a_max / v)
    kp[0], kv[0] = r * r, 2.0 * r


def entry_rows(const double[:] v, double h_d, double rate_min, double rate_max,
               const double[:] a_max):
    """(Kp, Kv) of :func:`entry_gains` on rows of shape (k,) (``v`` and ``a_max`` per row)."""
    cdef Py_ssize_t i, k = v.shape[0]
    kp_out, kv_out = np.empty(k), np.empty(k)
    cdef double[::1] kp = kp_out
    cdef double[::1] kv = kv_out
    for i in range(k):
        _entry(v[i], h_d, rate_min, rate_max, a_max[i], &kp[i], &kv[i])
    return kp_out, kv_out


def adaptive_cycle(double h_d, double phi_p, double phi_v, double a_max, double xi,
                   double rate_min, double rate_max, bint binding, const double[:] h,
                   const double[:] hd,
                   const double[:] hd0, const double[:] drift, const double[:] row_a_max,
                   const unsigned char[:] moved, unsigned char[::1] active, double[::1] kp0,
                   double[::1] kv0, double[::1] h_on, unsigned char[::1] approach,
                   double[::1] depth, unsigned char[::1] status):
    r"""One cycle of :class:`AdaptiveGains`' POSITION rows on its latched arrays, in place.

    A row is inside when :math:`h \leq h_d`, or active and :math:`h \leq h_{on}` (its
    activation height), or (``binding``) it enters: approaching from above that, no higher
    than any entry gains reach and with :func:`entry_gains` asking a deceleration, or it is
    approaching with :math:`\dot h^2 \geq a_{max} h` (the budget's early activation);
    ``active`` becomes that. A row inside latches (``NEW``) when it entered, was not active,
    its bound moved, or it approached a moving bound and now has :math:`\dot h \geq 0`: the
    entry's gains, else eq. 27's at (h, hd0) within its budget (:func:`activation_gains`);
    h_on = max(h, h_d), ``approach`` where its bound moved and hd0 < 0. Rows outside are
    reset (gains 0, ``h_on = h_d``, no approach).

    Args:
        h_d: activation margin, > 0.
        phi_p: spring density in [1/unit].
        phi_v: damper density in [1/unit].
        a_max: the formulation's budget in [unit/s^2] (inf: none).
        xi: damping coefficient, >= 1.
        rate_min: smallest slope in [1/s].
        rate_max: largest slope in [1/s] (1/dt).
        binding: the binding entry on (:class:`AdaptiveGains`, "Binding entry").
        h: constraint values, shape (m,).
        hd: their rates, shape (m,).
        hd0: the approach a latch reads (hd, or what a bound event imposes), shape (m,).
        drift: the rows' drift, shape (m,).
        row_a_max: the robot's figure per row, shape (m,), or None; the budget is the smaller.
        moved: 1 where the bound had an event this cycle, shape (m,), or None (none).
        active: the rows active last cycle (uint8), shape (m,); written: this cycle's.
        kp0: latched Kp per row; written.
        kv0: latched Kv per row; written.
        h_on: activation height per row; written.
        approach: 1 where the latch followed a bound moving in (uint8); written.
        depth: written: the depth below the margin, max(h_d - h, 0), shape (m,).
        status: written: the ``NEW`` and ``MARGIN`` bits per row, shape (m,).

    Returns:
        (rows inside, rows latched, rows left, (Kp, Kv, lower) or None): the rows, new arrays
        of shape (m,), when some row is inside.
    """
    cdef Py_ssize_t i, m = h.shape[0]
    cdef Py_ssize_t n_inside = 0, n_new = 0, n_left = 0
    cdef bint was, inside, margin, ev, entering
    cdef double a, d, hi, hdi, v, kp_e = 0.0, kv_e = 0.0
    cdef double s = sqrt(1.0 - xi ** -2)
    cdef bint has_rows = row_a_max is not None, has_moved = moved is not None
    for i in range(m):
        hi, hdi, was = h[i], hd[i], active[i]
        ev = has_moved and moved[i]
        a = a_max
        if has_rows:
            a = _np_min(row_a_max[i], a_max)
        margin = hi <= h_d or (was and hi <= h_on[i])
        inside, entering = margin, False
        if not inside and hdi < 0.0:
            if binding:  # the highest entry any gains give: h_c = 2 v / r, r >= rate_min's
                v = -hdi  # or the budget's
                if hi <= _np_max(2.0 * v / rate_min, v * v / a if a > 0.0 else INFINITY):
                    _entry(v, h_d, rate_min, rate_max, a, &kp_e, &kv_e)
                    entering = -kv_e * hdi - kp_e * hi >= 0.0
            inside = entering or hdi * hdi >= a * hi
        d = h_d - hi
        d = depth[i] = 0.0 if d < 0.0 else d  # np.maximum(., 0): NaN stays
        status[i] = MARGIN if margin else 0
        if inside:
            n_inside += 1
            if entering or not was or ev or (approach[i] and hdi >= 0.0):
                status[i] |= NEW
                n_new += 1
                if entering:
                    kp0[i], kv0[i] = kp_e, kv_e
                else:
                    _eq27(hi, hd0[i], h_d, xi, s, rate_min, rate_max, a, 1.0 + phi_p * d,
                          1.0 + phi_v * d, &kp0[i], &kv0[i])
                h_on[i] = _np_max(hi, h_d)
                approach[i] = ev and hd0[i] < 0.0
        else:
            n_left += was
            kp0[i], kv0[i], h_on[i], approach[i] = 0.0, 0.0, h_d, 0
        active[i] = inside
    if n_inside == 0:
        return n_inside, n_new, n_left, None
    return n_inside, n_new, n_left, _odi_rows(kp0, kv0, phi_p, phi_v, depth, h, hd, drift,
                                              active)


def damper_rows(double kp, double kv, double h_d, bint always, const double[:] h,
                const double[:] hd, const double[:] drift, unsigned char[::1] active,
                double[::1] lower, double[::1] kps, double[::1] kvs):
    r"""The velocity damper's rows (eq. 19), written into (active, lower, Kp, Kv), each (m,).

    .. math:: \text{lower} = -K_v \dot h - K_p h - \text{drift} \ (h \leq h_d \text{ or always})

    Args:
        kp: alpha / dt in [1/s^2].
        kv: 1 / dt in [1/s].
        h_d: activation margin (ignored when ``always``).
        always: every row active.
        h: constraint values, shape (m,).
        hd: their rates, shape (m,).
        drift: the rows' drift, shape (m,).
        active: written: 1 where the row is enforced (uint8).
        lower: written: the rows' lower bounds.
        kps: written: Kp per row (0 where inactive).
        kvs: written: Kv per row (0 where inactive).
    """
    cdef Py_ssize_t i, m = h.shape[0]
    cdef bint on
    for i in range(m):
        on = always or h[i] <= h_d
        active[i] = on
        lower[i] = -kv * hd[i] - kp * h[i] - drift[i] if on else -INFINITY
        kps[i], kvs[i] = (kp, kv) if on else (0.0, 0.0)


def viability_rows(double h_d, double dt, const double[:] h, const double[:] hd,
                   const double[:] drift, unsigned char[::1] active, double[::1] alpha,
                   unsigned char[::1] on, double[::1] lower, double[::1] kp, double[::1] kv):
    r"""Eq. 21's rows, written into (on, lower, Kp, Kv), each (m,); its state in place.

    A row inside the margin latches :math:`\alpha = \dot h^2 / h_d` the first cycle it
    approaches and stays active while inside; then
    :math:`\text{lower} = -(\dot h + \sqrt{\alpha \max(h, 0)}) / dt - \text{drift}`.

    Args:
        h_d: activation margin, > 0.
        dt: control period in [s].
        h: constraint values, shape (m,).
        hd: their rates, shape (m,).
        drift: the rows' drift, shape (m,).
        active: the rows active last cycle (uint8), shape (m,); written: this cycle's.
        alpha: the latched alpha per row; written: 0 where inactive.
        on: written: this cycle's active rows (uint8), the rows' copy.
        lower: written: the rows' lower bounds.
        kp: written: the equivalent Kp per row.
        kv: written: Kv per row (1/dt where active).
    """
    cdef Py_ssize_t i, m = h.shape[0]
    cdef bint inside, new
    cdef double root
    for i in range(m):
        inside = h[i] <= h_d
        new = inside and not active[i] and hd[i] < 0.0
        if new:
            alpha[i] = hd[i] * hd[i] / h_d  # alpha = 2 hdd_const
        on[i] = active[i] = inside and (active[i] or new)
        if not on[i]:
            alpha[i] = 0.0
        root = sqrt(alpha[i] * _np_max(h[i], 0.0))
        lower[i] = -(hd[i] + root) / dt - drift[i] if on[i] else -INFINITY
        kp[i] = root / (dt * h[i]) if on[i] and h[i] > 0.0 else 0.0
        kv[i] = 1.0 / dt if on[i] else 0.0


def delprete_bounds(const double[:] h, const double[:] hd, double a, double dt):
    """Del Prete's lower bound on hdd per row (``viability_delprete``'s docstring), (m,)."""
    cdef Py_ssize_t i, m = h.shape[0]
    out = np.empty(m)
    cdef double[::1] bound = out
    cdef double dt2 = dt ** 2
    cdef double k_q3 = 2.0 / dt2, k_b = 2.0 * dt, a_dt2 = a * dt2, k_c = 2.0 * a
    cdef double k_delta = 4.0 * dt2, k_root = 2.0 * dt2
    cdef double hi, hdi, stop, q3, slow, pos, b, c, delta, root, via
    for i in range(m):
        hi, hdi = h[i], hd[i]
        stop = -hdi / dt  # the acceleration that stops the row in one step
        q3 = k_q3 * (-hi - dt * hdi)
        slow = _np_max(hdi * hdi / (2.0 * hi), stop) if hi != 0.0 else 0.0
        pos = q3 if (hdi > 0.0 or q3 < stop) else slow
        b = k_b * hdi - a_dt2
        c = hdi * hdi - k_c * (hi + dt * hdi)
        delta = b * b - k_delta * c
        root = (-b - sqrt(_np_max(delta, 0.0))) / k_root
        via = _np_min(root if delta >= 0.0 else stop, stop)
        bound[i] = _np_max(pos, via)
    return out
