# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False
r"""The per-cycle writes of :class:`~controller_pkg.qp.qp_builder.QpBuilder`: native (Cython).

The builder evaluates its tasks, contacts and constraints (Python objects), then these loops
write their rows into its preallocated arrays (``tau`` eliminated, the default form):

.. math::
    Q_k = \sqrt{W_k}\,J_k, \quad r_k = \sqrt{W_k}\,(u_k - \text{drift}_k); \quad
    A = [M_{1:6} \;\; -J_{f,1:6}^T], \quad b = -N_{1:6}; \quad
    T = [M_a \;\; -J_{f,a}^T], \quad -\tau_{max} - N_a \leq T x \leq \tau_{max} - N_a

then, after the cost's products (:math:`H = H_0 + Q^T Q`, :math:`g = -Q^T r`, BLAS), the
joint tasks' diagonal and the constraint rows :math:`J_h \dot v \geq \text{lower}`. Each figure
is computed in the order NumPy's element-wise operations used (the build turns off fused
multiply-adds): the arrays come out the same to the last bit.
"""

from libc.math cimport sqrt


def write_cost_rows(double[:, :] Q, double[:] r_ls, list task_terms):
    """Rows of the non-joint tasks into ``Q[:, :nv]`` and ``r_ls``; returns the rows written.

    Args:
        Q: least-squares rows of the cost, shape (m_ls, >= nv).
        r_ls: their targets, shape (m_ls,).
        task_terms: the tasks' ``TaskTerms`` (J (m, nv), weight, desired, drift (m,)).
    """
    cdef Py_ssize_t r = 0, i, j, m, nv
    cdef const double[:, :] J
    cdef const double[:] w, desired, drift
    cdef double sw
    for terms in task_terms:
        J, w, desired, drift = terms.J, terms.weight, terms.desired, terms.drift
        m, nv = J.shape[0], J.shape[1]
        for i in range(m):
            sw = sqrt(w[i])
            for j in range(nv):
                Q[r + i, j] = J[i, j] * sw
            r_ls[r + i] = sw * (desired[i] - drift[i])
        r += m
    return r


def write_contacts(double[:, :] A, double[:] b, double[:, :] Jf, double[:, :] C,
                   list contact_rows, const Py_ssize_t[:, :] places):
    """Each contact's equality rows, force Jacobian and friction rows.

    Args:
        A: equality matrix, shape (n_eq, n); its ``[r0:r1, :nv]`` get the contact's J.
        b: equality right-hand side, shape (n_eq,).
        Jf: force Jacobians of all contacts, shape (nf, nv).
        C: inequality matrix, shape (n_in, n).
        contact_rows: the contacts' ``ContactRows``.
        places: per contact (equality row r0, friction row i0, force column f0 in x, force
            row in Jf), shape (k, 4).
    """
    cdef Py_ssize_t k, i, j, r0, i0, f0, jf0
    cdef const double[:, :] src
    cdef const double[:] rhs
    for k in range(len(contact_rows)):
        rows = contact_rows[k]
        r0, i0, f0, jf0 = places[k, 0], places[k, 1], places[k, 2], places[k, 3]
        src, rhs = rows.J, rows.rhs
        for i in range(src.shape[0]):
            for j in range(src.shape[1]):
                A[r0 + i, j] = src[i, j]
            b[r0 + i] = rhs[i]
        src = rows.force_jacobian
        for i in range(src.shape[0]):
            for j in range(src.shape[1]):
                Jf[jf0 + i, j] = src[i, j]
        src = rows.friction
        for i in range(src.shape[0]):
            for j in range(src.shape[1]):
                C[i0 + i, f0 + j] = src[i, j]


def write_dynamics(double[:, :] A, double[:] b, double[:, :] C, double[:] l, double[:] u,
                   double[:] T0, const double[:, :] M, const double[:] N,
                   const double[:, :] Jf, const double[:] tau_max, Py_ssize_t f0,
                   Py_ssize_t t0):
    """The floating base's rows of (1) as the equality, tau's map as rows of C, its bounds.

    Args:
        A, b: equality matrix and right-hand side (rows 0-5 written).
        C, l, u: inequality matrix and bounds (rows ``t0:t0 + na`` written).
        T0: tau at x = 0, N_a, shape (na,) (written).
        M: joint-space inertia, shape (nv, nv).
        N: nonlinear effects, shape (nv,).
        Jf: force Jacobians, shape (nf, nv).
        tau_max: torque limits, shape (na,).
        f0: first force column of x.
        t0: first torque row of C.
    """
    cdef Py_ssize_t i, j, nv = M.shape[0], nf = Jf.shape[0], na = tau_max.shape[0]
    for i in range(6):
        for j in range(nv):
            A[i, j] = M[i, j]
        for j in range(nf):
            A[i, f0 + j] = -Jf[j, i]
        b[i] = -N[i]
    for i in range(na):
        for j in range(nv):
            C[t0 + i, j] = M[6 + i, j]
        for j in range(nf):
            C[t0 + i, f0 + j] = -Jf[j, 6 + i]
        T0[i] = N[6 + i]
        l[t0 + i] = -tau_max[i] - T0[i]
        u[t0 + i] = tau_max[i] - T0[i]


def write_joint_costs(double[:, :] H, double[:] g, list joint_terms):
    """Joint tasks (J selects columns): their weights on H's diagonal, their targets in g.

    Args:
        H: cost Hessian, shape (n, n).
        g: cost gradient, shape (n,).
        joint_terms: (``TaskTerms``, its columns as an index array) per joint task.
    """
    cdef Py_ssize_t i, c
    cdef const double[:] w, desired, drift
    cdef const Py_ssize_t[:] cols
    for terms, columns in joint_terms:
        w, desired, drift, cols = terms.weight, terms.desired, terms.drift, columns
        for i in range(cols.shape[0]):
            c = cols[i]
            H[c, c] = H[c, c] + w[i]
            g[c] = g[c] - w[i] * (desired[i] - drift[i])


def write_constraint_rows(double[:, :] C, double[:] l, list evaluated,
                          const Py_ssize_t[:] starts, double infinity):
    """Each constraint's rows: J_h into ``C[i0:i1, :nv]``, lower into ``l`` (at least -inf).

    Args:
        C: inequality matrix, shape (n_in, n).
        l: its lower bounds, shape (n_in,).
        evaluated: (geometry ``ConstraintRows``, ``FormulationRows``) per constraint.
        starts: first row of C of each constraint.
        infinity: what stands for an infinite bound (lower bounds are clipped at -infinity).
    """
    cdef Py_ssize_t k, i, j, i0
    cdef const double[:, :] J
    cdef const double[:] lower
    cdef double x
    for k in range(len(evaluated)):
        rows, frows = evaluated[k]
        J, lower, i0 = rows.J, frows.lower, starts[k]
        for i in range(J.shape[0]):
            for j in range(J.shape[1]):
                C[i0 + i, j] = J[i, j]
            x = lower[i]
            l[i0 + i] = x if (x >= -infinity or x != x) else -infinity  # np.maximum


def write_folded_bounds(double[:] l, double[:] u, double[:] selected_lower, list formulation_rows,
                        const Py_ssize_t[:] targets, const double[:] coefficients,
                        Py_ssize_t start, double infinity):
    r"""The folded rows' bounds: per entry of x, the max of its lowers and the min of its uppers.

    Row i of a folded constraint, :math:`c_i x_j \geq \text{lower}_i`, bounds x_j from below
    by lower_i / c_i when c_i > 0, from above when c_i < 0 (see ``qp.column_fold``).

    Args:
        l, u: the bounds of C; rows ``start:`` (one per folded entry) written.
        selected_lower: each folded row's lower bound (at least -infinity), shape (m,)
            (written: the row form's l of those rows).
        formulation_rows: the folded constraints' ``FormulationRows``, in the builder's order.
        targets: the folded row (from ``start``) each of the m rows goes into.
        coefficients: c_i of each of the m rows.
        start: first folded row of C.
        infinity: what stands for an infinite bound.
    """
    cdef Py_ssize_t i, j, r = 0
    cdef const double[:] lower
    cdef double x, c, b
    for i in range(start, l.shape[0]):
        l[i] = -infinity
        u[i] = infinity
    for frows in formulation_rows:
        lower = frows.lower
        for i in range(lower.shape[0]):
            x = lower[i]
            if not (x >= -infinity or x != x):
                x = -infinity  # np.maximum, as write_constraint_rows
            selected_lower[r] = x
            j, c = start + targets[r], coefficients[r]
            r += 1
            if x != x:
                l[j] = x  # a NaN row: the QP fails as the row form's would
            elif x > -infinity:
                b = x / c
                if c > 0:
                    if b > l[j]:
                        l[j] = b
                elif b < u[j]:
                    u[j] = b
