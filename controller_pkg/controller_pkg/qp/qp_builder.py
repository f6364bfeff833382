"""Assembly of the whole-body QP from tasks, contacts and constraints."""

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from controller_pkg.constraints.acceleration_capacity import AccelerationCapacity
from controller_pkg.contacts.contact import Contact
from controller_pkg.errors import ConfigurationError
from controller_pkg.kinematics import KinematicsState
from controller_pkg.qp.column_fold import ColumnFold
from controller_pkg.qp.constraint_pair import ConstraintPair
from controller_pkg.qp.qp_assembly import (
    write_constraint_rows,
    write_contacts,
    write_cost_rows,
    write_dynamics,
    write_folded_bounds,
    write_joint_costs,
)
from controller_pkg.qp.qp_problem import QP_INFINITY, QpLayout, QpProblem
from controller_pkg.robot_model import RobotModel
from controller_pkg.tasks.task import Task

#: Name of the block of C that holds the folded rows (see :mod:`~controller_pkg.qp.column_fold`).
FOLDED_BLOCK = "folded_columns"
#: Priority of the torque rows when the QP is relaxed: 0, never relaxed, like the friction
#: cones (actuation limits are what the user constraints must stay compatible with).
TORQUE_PRIORITY = 0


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
    Both forms have the same optimum. The rows of the constraints whose geometry selects one
    entry of vdot per row (``column_selection``: joint position and velocity bounds) are folded
    into one two-sided row per entry, the last block of C (:mod:`~controller_pkg.qp.column_fold`;
    ``QpProblem.row_form`` unfolds it). The cost is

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
        fold_columns: fold the column-selecting rows (default); False: C is the row form
            (every constraint's rows as its geometry gave them: for comparisons).
    """

    def __init__(self, robot: RobotModel, tasks: Sequence[Task], contacts: Sequence[Contact],
                 constraints: Sequence[ConstraintPair], dt: float, *,
                 eliminate_torque: bool = True, regularization=(1e-6, 0.0, 1e-6),
                 tau_max=None, fold_columns: bool = True):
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
        self.fold_columns = bool(fold_columns)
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
        rows = QpLayout(nv, na, nf, not self.eliminate_torque, tuple(eq), tuple(ineq),
                        tuple(levels))
        self.layout = self._fold(rows) if self.fold_columns else rows
        n_in = self.layout.in_blocks[-1][2]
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
        # the columns of v each joint task selects (None: a task with rows of its own)
        self._task_columns = [None if t.selection is None else
                              np.asarray(t.selection, dtype=np.intp) for t in self.tasks]
        self._sw_tau = np.sqrt(self.w_tau)
        # per contact: (equality row, friction row, force column in x, force row in Jf)
        places, f0 = [], self._fs.start
        for (_, r0, _), (_, i0, _), c in zip(self.layout.eq_blocks[1:], self.layout.in_blocks,
                                             self.contacts, strict=False):
            places.append((r0, i0, f0, f0 - self._fs.start))
            f0 += c.n_forces
        self._contact_places = np.array(places, dtype=np.intp).reshape(-1, 4)
        self._tau_rows = tau
        self._n_contact_blocks = len(self.contacts)
        for _, i0, i1 in self.layout.in_blocks[:self._n_contact_blocks]:
            self._l[i0:i1] = 0.0  # friction rows: F f >= 0
        fold = self.layout.fold
        folded = [p.geometry.column_selection is not None for p in self.constraints] \
            if fold else [False] * len(self.constraints)
        self._row_constraints = [i for i, f in enumerate(folded) if not f]
        self._folded_constraints = [i for i, f in enumerate(folded) if f]
        first = self._n_contact_blocks + 1
        self._constraint_starts = np.array(
            [i0 for _, i0, _ in self.layout.in_blocks[first:first + len(self._row_constraints)]],
            dtype=np.intp)
        if fold:
            columns, _, rows, targets, coefficients = fold.arrays
            self._C[fold.start + np.arange(columns.size), columns] = 1.0
            self._targets, self._coefficients = targets, coefficients
            self._selected_lower = np.full(rows.size, -QP_INFINITY)
        else:
            self._selected_lower = None
        # views written every cycle, made once (a view costs about as much as a small write)
        ls = self._ls
        self._H_ls, self._H0_ls, self._g_ls, self._Q_t = self._H[ls, ls], self._H0[ls, ls], \
            self._g[ls], self._Q.T

    def _fold(self, rows: QpLayout) -> QpLayout:
        """The layout with the column-selecting constraints' rows folded (the row form's if none).

        Raises:
            ConfigurationError: a geometry's column selection that does not fit its rows.
        """
        n_fixed = len(rows.in_blocks) - len(self.constraints)
        blocks, levels = list(rows.in_blocks[:n_fixed]), list(rows.in_priorities[:n_fixed])
        kept = list(range(blocks[-1][2]))  # friction cones and torque rows stay first
        folded, columns, coefficients, folded_levels = [], [], [], []
        for p, (name, start, stop), level in zip(self.constraints, rows.in_blocks[n_fixed:],
                                                 rows.in_priorities[n_fixed:], strict=True):
            sel = p.geometry.column_selection
            if sel is None:
                blocks.append((name, len(kept), len(kept) + stop - start))
                levels.append(level)
                kept += range(start, stop)
                continue
            cols, coefs = np.asarray(sel.columns), np.asarray(sel.coefficients, dtype=float)
            fits = cols.shape == (stop - start,) and coefs.shape == cols.shape and np.all(
                (cols >= 0) & (cols < rows.nv) & np.isfinite(coefs) & (coefs != 0))
            if not fits:
                raise ConfigurationError(f"constraints.{name}", f"its column selection does not "
                                         f"fit its {stop - start} rows of vdot ({rows.nv})")
            folded += range(start, stop)
            columns += [int(c) for c in cols]
            coefficients += [float(c) for c in coefs]
            folded_levels.append(level)
        if not folded_levels:
            return rows
        entries = sorted(set(columns))
        where = {c: k for k, c in enumerate(entries)}
        blocks.append((FOLDED_BLOCK, len(kept), len(kept) + len(entries)))
        levels.append(min(folded_levels))
        fold = ColumnFold(len(kept), tuple(entries), tuple(kept), tuple(folded),
                          tuple(where[c] for c in columns), tuple(coefficients), rows)
        return replace(rows, in_blocks=tuple(blocks), in_priorities=tuple(levels), fold=fold)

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
        A, b, C, l, u = self._A, self._b, self._C, self._l, self._u
        M, N = data.M, data.nle
        Q, r_ls = self._Q, self._r
        cost_terms, joint_terms = [], []
        for task, columns in zip(self.tasks, self._task_columns, strict=True):
            terms = task.terms(robot, kin)
            if columns is None:
                cost_terms.append(terms)
            else:
                joint_terms.append((terms, columns))
        r = write_cost_rows(Q, r_ls, cost_terms)
        Jf = self._Jf
        write_contacts(A, b, Jf, C, [c.evaluate(robot, kin) for c in self.contacts],
                       self._contact_places)
        # equation of motion (1)
        T0 = self._T0
        if self.eliminate_torque:  # rows of C: tau = M_a vdot - J_fa^T f + N_a
            write_dynamics(A, b, C, l, u, T0, M, N, Jf, self.tau_max, self._fs.start,
                           self._tau_rows.start)
            if self._sw_tau > 0:
                np.multiply(self._T, self._sw_tau, out=Q[r:])
                np.multiply(T0, -self._sw_tau, out=r_ls[r:])
        else:
            eq0, nv, fs = lay.eq_blocks[0][2], lay.nv, self._fs
            A[:eq0, :nv] = M
            A[:eq0, fs] = -Jf.T
            b[:eq0] = -N
        H, g, Qt = self._H, self._g, self._Q_t
        np.add(self._H0_ls, Qt @ Q, out=self._H_ls)
        np.matmul(Qt, -r_ls, out=self._g_ls)
        write_joint_costs(H, g, joint_terms)
        # constraint rows (10): J_h vdot >= lower, with what the robot can give each row
        # for the formulations that read it
        evaluated = []
        capacity = self.capacity.update(kin) if self._read_capacity else None
        for p in self.constraints:
            rows = p.geometry.evaluate(robot, kin, t)
            if p.formulation.reads_achievable_deceleration:
                rows = rows.with_a_max(p.geometry.achievable_deceleration(rows, capacity))
            evaluated.append((rows, p.formulation.rows(rows, self.dt)))
        selected = self._selected_lower
        if selected is None:
            write_constraint_rows(C, l, evaluated, self._constraint_starts, QP_INFINITY)
        else:
            write_constraint_rows(C, l, [evaluated[i] for i in self._row_constraints],
                                  self._constraint_starts, QP_INFINITY)
            write_folded_bounds(l, u, selected, [evaluated[i][1] for i in
                                                 self._folded_constraints],
                                self._targets, self._coefficients, lay.fold.start, QP_INFINITY)
        return QpProblem(H, g, A, b, C, l, u, self._T, T0, lay, tuple(evaluated), selected)
