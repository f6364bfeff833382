"""Assembly of the whole-body QP from tasks, contacts and constraints."""

from collections.abc import Sequence

import numpy as np

from controller_pkg.constraints.acceleration_capacity import AccelerationCapacity
from controller_pkg.contacts.contact import Contact
from controller_pkg.errors import ConfigurationError
from controller_pkg.kinematics import KinematicsState
from controller_pkg.qp.constraint_pair import ConstraintPair
from controller_pkg.qp.qp_problem import QpLayout, QpProblem
from controller_pkg.robot_model import RobotModel
from controller_pkg.tasks.task import Task

#: What stands for an infinite bound in C's rows (ProxSuite is given finite numbers).
QP_INFINITY = 1e20
#: Priority of the torque rows when the QP is relaxed: 0, never relaxed, like the friction
#: cones (actuation limits are what the user constraints must stay compatible with).
TORQUE_PRIORITY = 0


def _as_slice(columns: np.ndarray) -> slice | np.ndarray:
    """A run of consecutive column indices as a slice (a view, not a gather), else as given."""
    start = int(columns[0])
    if columns.size == columns[-1] - start + 1 and np.all(np.diff(columns) == 1):
        return slice(start, start + columns.size)
    return columns


class QpBuilder:
    r"""Builds the QP of one cycle into preallocated arrays.

    Decision vector :math:`\chi = [\dot v, \tau, f]` (``eliminate_torque=False``) with

    .. math::
        [M \;\; -S^T \;\; -J_f^T]\,\chi = -N, \quad J_c \dot v = \text{rhs}_c, \quad
        F f \geq 0, \quad \tau_{\min} \leq \tau \leq \tau_{\max}, \quad
        J_h \dot v \geq \text{lower}

    or :math:`x = [\dot v, f]` (``eliminate_torque=True``, the default: about half the solve
    time): the 6 floating-base rows of (1) are the equality and
    :math:`\tau = M_a \dot v + N_a - J_{f,a}^T f` (the actuated rows) is bounded through rows of C.
    Both forms have the same optimum. The cost is

    .. math:: \tfrac12 \sum_k \|J_k \dot v + \dot J_k v - u_k\|^2_{W_k}
        + \tfrac12 (w_{\dot v} \|\dot v\|^2 + w_\tau \|\tau\|^2 + w_f \|f\|^2)

    Args:
        robot: the robot model.
        tasks: the tasks (cost terms).
        contacts: the contacts (equalities and forces).
        constraints: geometry x formulation pairs (inequality rows).
        dt: control period in [s], passed to the formulations.
        eliminate_torque: x = [vdot, f] instead of [vdot, tau, f].
        regularization: weights (w_vdot, w_tau, w_force), each >= 0.
        tau_max: torque limits in [Nm], shape (n_joints,); default the model's.
    """

    def __init__(self, robot: RobotModel, tasks: Sequence[Task], contacts: Sequence[Contact],
                 constraints: Sequence[ConstraintPair], dt: float, *,
                 eliminate_torque: bool = True, regularization=(1e-6, 0.0, 1e-6),
                 tau_max=None):
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigurationError("dt", f"control period must be > 0 [s], got {dt}")
        reg = np.asarray(regularization, dtype=float)
        if reg.shape != (3,) or not np.all(np.isfinite(reg)) or np.any(reg < 0):
            raise ConfigurationError("qp.regularization", "expected 3 weights >= 0")
        names = [x.name for x in tasks] + [c.name for c in contacts] + \
            [p.name for p in constraints]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ConfigurationError("names", f"tasks, contacts and constraints share {dup}")
        for p in constraints:
            if isinstance(p.level, bool) or not isinstance(p.level, int) or p.level < 1:
                raise ConfigurationError(f"constraints.{p.name}.priority",
                                         f"an integer >= 1 (1 most important), got {p.level!r}")
        self.robot, self.dt = robot, float(dt)
        self.tasks, self.contacts = list(tasks), list(contacts)
        self.constraints = list(constraints)
        self.eliminate_torque = bool(eliminate_torque)
        self.w_vdot, self.w_tau, self.w_force = (float(w) for w in reg)
        tau_max = robot.limits.tau_max if tau_max is None else np.asarray(tau_max, float)
        if tau_max.shape != (robot.n_joints,) or np.any(tau_max <= 0):
            raise ConfigurationError("qp.tau_max", f"expected {robot.n_joints} values > 0")
        self.tau_max = tau_max.copy()
        self.capacity = AccelerationCapacity(robot, self.contacts, self.tau_max, self.dt)
        self._read_capacity = any(p.formulation.reads_achievable_deceleration
                                  for p in self.constraints)
        self._allocate()

    def _allocate(self) -> None:
        nv, na = self.robot.nv, self.robot.n_joints
        nf = sum(c.n_forces for c in self.contacts)
        n_tau_x = 0 if self.eliminate_torque else na
        n = nv + n_tau_x + nf
        eq, row = [], 0
        n_eom = 6 if self.eliminate_torque else nv
        eq.append(("dynamics", row, row + n_eom))
        row += n_eom
        for c in self.contacts:
            eq.append((c.name, row, row + c.n_equalities))
            row += c.n_equalities
        n_eq = row
        ineq, levels, row = [], [], 0
        for c in self.contacts:
            ineq.append((f"{c.name}.friction", row, row + c.n_friction_rows))
            levels.append(0)
            row += c.n_friction_rows
        ineq.append(("torque", row, row + na))
        levels.append(TORQUE_PRIORITY)
        row += na
        for p in self.constraints:
            ineq.append((p.name, row, row + p.geometry.n_rows))
            levels.append(p.level)
            row += p.geometry.n_rows
        n_in = row
        self.layout = QpLayout(nv, na, nf, not self.eliminate_torque, tuple(eq), tuple(ineq),
                               tuple(levels))
        self._H, self._g = np.zeros((n, n)), np.zeros(n)
        self._A, self._b = np.zeros((n_eq, n)), np.zeros(n_eq)
        self._C = np.zeros((n_in, n))
        self._l, self._u = np.full(n_in, -QP_INFINITY), np.full(n_in, QP_INFINITY)
        tau = self.layout.rows("torque")
        if self.eliminate_torque:
            self._T = self._C[tau]  # a view: the torque rows of C are the torque map
        else:
            self._T = np.zeros((na, n))
            self._T[:, nv:nv + na] = np.eye(na)
            self._A[6:nv, nv:nv + na] = -np.eye(na)  # -S^T
            self._C[tau, nv:nv + na] = np.eye(na)
            self._l[tau], self._u[tau] = -self.tau_max, self.tau_max
        self._T0 = np.zeros(na)
        self._Jf = np.zeros((nf, nv))
        # least-squares rows of the cost: sqrt(W) (J x - (u - drift)) of the tasks that are not
        # joint selections, then (when tau is eliminated and w_tau > 0) sqrt(w_tau) tau; joint
        # tasks add a diagonal, the regularization is a constant Hessian (BLAS products of
        # these sizes cost about 10 GFlop/s here: flops matter). Task rows touch vdot only: without
        # torque rows, Q has nv columns and the rest of H is the constant regularization.
        self._m_tasks = sum(t.dim for t in self.tasks if t.selection is None)
        tau_rows = self.eliminate_torque and self.w_tau > 0
        m_ls = self._m_tasks + (na if tau_rows else 0)
        self._ls = slice(0, n if tau_rows else nv)  # the columns (and rows) of H that Q fills
        self._Q, self._r = np.zeros((m_ls, self._ls.stop)), np.zeros(m_ls)
        self._H0 = np.zeros((n, n))
        self._H0[:nv, :nv] = self.w_vdot * np.eye(nv)
        if not self.eliminate_torque:
            self._H0[nv:nv + na, nv:nv + na] = self.w_tau * np.eye(na)
        self._fs = self.layout.force_slice
        self._H0[self._fs, self._fs] = self.w_force * np.eye(nf)
        self._H[:] = self._H0
        self._H_diagonal = self._H.reshape(-1)[::n + 1]  # a view: H's diagonal, written in place
        # the columns of v each joint task selects, as slices where they are a run
        self._task_columns = [None if t.selection is None else _as_slice(t.selection)
                              for t in self.tasks]
        self._sw_tau = np.sqrt(self.w_tau)
        self._contact_force_slices = []
        f0 = self._fs.start
        for c in self.contacts:
            self._contact_force_slices.append(slice(f0, f0 + c.n_forces))
            f0 += c.n_forces
        self._tau_rows = tau
        self._n_contact_blocks = len(self.contacts)
        self._v_columns = slice(0, nv)
        for _, i0, i1 in self.layout.in_blocks[:self._n_contact_blocks]:
            self._l[i0:i1] = 0.0  # friction rows: F f >= 0
        # views written every cycle, made once (a view costs about as much as a small write)
        nv, fs, eq0 = self.layout.nv, self._fs, self.layout.eq_blocks[0][2]
        ls = self._ls
        self._H_ls, self._H0_ls, self._g_ls, self._Q_t = self._H[ls, ls], self._H0[ls, ls], \
            self._g[ls], self._Q.T
        self._A_eom, self._A_eom_f, self._b_eom = self._A[:eq0, :nv], self._A[:eq0, fs], \
            self._b[:eq0]
        self._T_v, self._T_f = self._T[:, :nv], self._T[:, fs]
        self._Jf_base_t, self._Jf_joints_t = self._Jf[:, :6].T, self._Jf[:, 6:].T
        self._l_tau, self._u_tau = self._l[tau], self._u[tau]
        self._neg_tau_max = -self.tau_max
        # per block of C, the read-only array last written there: a contact's friction rows
        # or a geometry's Jacobian that come back as the same read-only array every cycle
        # (joint bounds, friction pyramids) are constant and written once
        self._constant = dict.fromkeys(start for _, start, _ in self.layout.in_blocks)

    def _write_block(self, i0: int, i1: int, columns: slice, value: np.ndarray) -> None:
        """``C[i0:i1, columns] = value``, unless ``value`` is the read-only array written last.

        A read-only array that owns its data cannot change: it is what a geometry or a contact
        returns for rows that do not depend on the state.
        """
        if value is self._constant[i0]:
            return
        self._C[i0:i1, columns] = value
        self._constant[i0] = None if value.flags.writeable or value.base is not None \
            else value

    def reset(self, kin: KinematicsState) -> None:
        """Restart: tasks take their hold targets, formulations forget their state."""
        for task in self.tasks:
            task.reset(self.robot, kin)
        self.capacity.reset(kin)
        for p in self.constraints:
            p.geometry.reset(self.robot, kin)
            p.formulation.reset()

    def build(self, kin: KinematicsState, t: float) -> QpProblem:
        """The QP at the state held by ``kin`` (kinematics and dynamics updated) at time t [s]."""
        robot, data, lay = self.robot, kin.data, self.layout
        nv, fs = lay.nv, self._fs
        A, b, C, l, u = self._A, self._b, self._C, self._l, self._u
        M, N = data.M, data.nle
        Q, r_ls, r = self._Q, self._r, 0
        joint_terms = []
        for task, columns in zip(self.tasks, self._task_columns, strict=True):
            terms = task.terms(robot, kin)
            if columns is not None:
                joint_terms.append((terms, columns))
                continue
            m = task.dim
            sw = np.sqrt(terms.weight)
            np.multiply(terms.J, sw[:, None], out=Q[r:r + m, :nv])
            r_ls[r:r + m] = sw * (terms.desired - terms.drift)
            r += m
        # contacts
        Jf = self._Jf
        eq0 = lay.eq_blocks[0][2]
        for c, (_, r0, r1), (_, i0, i1), cf in zip(
            self.contacts, lay.eq_blocks[1:], lay.in_blocks, self._contact_force_slices,
            strict=False,
        ):
            rows = c.evaluate(robot, kin)
            A[r0:r1, :nv] = rows.J
            b[r0:r1] = rows.rhs
            Jf[cf.start - fs.start:cf.stop - fs.start] = rows.force_jacobian
            self._write_block(i0, i1, cf, rows.friction)
        # equation of motion (1)
        T0 = self._T0
        if self.eliminate_torque:
            self._A_eom[:] = M[:6]
            np.negative(self._Jf_base_t, out=self._A_eom_f)
            np.negative(N[:6], out=self._b_eom)
            T = self._T  # rows of C: tau = M_a vdot - J_fa^T f + N_a
            self._T_v[:] = M[6:]
            np.negative(self._Jf_joints_t, out=self._T_f)
            T0[:] = N[6:]
            np.subtract(self._neg_tau_max, T0, out=self._l_tau)
            np.subtract(self.tau_max, T0, out=self._u_tau)
            if self._sw_tau > 0:
                np.multiply(T, self._sw_tau, out=Q[r:])
                np.multiply(T0, -self._sw_tau, out=r_ls[r:])
        else:
            A[:eq0, :nv] = M
            A[:eq0, fs] = -Jf.T
            b[:eq0] = -N
        H, g, Qt = self._H, self._g, self._Q_t
        np.add(self._H0_ls, Qt @ Q, out=self._H_ls)
        np.matmul(Qt, -r_ls, out=self._g_ls)
        diagonal = self._H_diagonal
        for terms, cols in joint_terms:
            diagonal[cols] += terms.weight
            g[cols] -= terms.weight * (terms.desired - terms.drift)
        # constraint rows (10): J_h vdot >= lower, with what the robot can give each row
        # for the formulations that read it
        evaluated = []
        capacity = self.capacity.update(kin) if self._read_capacity else None
        for p, (_, i0, i1) in zip(self.constraints, lay.in_blocks[self._n_contact_blocks + 1:],
                                  strict=True):
            rows = p.geometry.evaluate(robot, kin, t)
            if p.formulation.reads_achievable_deceleration:
                rows = rows.with_a_max(p.geometry.achievable_deceleration(rows, capacity))
            frows = p.formulation.rows(rows, self.dt)
            self._write_block(i0, i1, self._v_columns, rows.J)
            np.maximum(frows.lower, -QP_INFINITY, out=l[i0:i1])
            evaluated.append((rows, frows))
        return QpProblem(H, g, A, b, C, l, u, self._T, T0, lay, tuple(evaluated))
