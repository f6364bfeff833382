r"""The relaxed QP of a cycle whose constraints cannot all hold: slacks, by priority.

When the hard QP (:class:`~controller_pkg.qp.QpProblem`) has no solution, its inequality rows
are relaxed level by level, most important first, as a hierarchy of slack QPs (Kanoun,
Lamiraux and Wieber 2011; the "stack of tasks with slacks" formulation, a cascade of QPs with
fixed shapes). Rows of priority 0 (the friction cones) and the equalities (the floating-base
dynamics, the contacts) are never relaxed. For each level :math:`p = 1, 2, \dots` with rows
:math:`C_p` (each normalised by its norm, so a slack is a distance in the decision space):

.. math:: (x_p, s_p) = \arg\min_{x, s}\ \tfrac12 \|s\|^2 + \epsilon\,(\tfrac12 x^T H x + g^T x)
    \quad \text{s.t.} \quad A x = b,\ \ l_0 \leq C_0 x \leq u_0,\ \
    l_q - r_q \leq C_q x \leq u_q + r_q\ (q < p),\ \ l_p \leq C_p x + s \leq u_p

(one free slack per bounded row of the level: a two-sided row needs only one) and
:math:`r_p = |s_p|` (plus a tolerance) fixes level p's relaxation for the levels below it.
Rows of lower priority are left out of level p's QP. A last QP minimises the tasks' cost on
the bounds moved by each row's relaxation (plus ``ROW_TOLERANCE`` and
``RELATIVE_ROW_TOLERANCE``: on the exact relaxed bounds the feasible set is a sliver, and
ProxQP did not converge on it in 10 000 outer iterations). When that last QP fails or no time
is left for it, the last level's x is the command: it holds every row as relaxed, but
minimises the tasks only as a regularisation (``TASK_WEIGHT``, ``X_REGULARIZATION``).

Guarantee: if the equalities and the priority-0 rows are feasible together, every level's QP is
feasible (the previous level's solution with :math:`s` the distance of :math:`C_p x` to
:math:`[l_p, u_p]` is a point of it), so the relaxed problem always has a solution. Each
level's violation :math:`\|r_p\|^2` is the least achievable without increasing any higher
level's (within the solver's tolerance ``eps_abs``, the row tolerance below and the
:math:`\epsilon = 10^{-6}` weight of the task cost); among the commands with these violations,
the last level picks the one of least task cost, up to a shift of the slacks of order epsilon
times the rows' multipliers. When the hard problem is feasible every :math:`r` is 0 and the
last level's optimum is the hard one's (scaling a cost does not move its minimiser) within that
shift. It is not a guarantee of safety for the robot: a relaxed row is a constraint that did
not hold, reported as such.

Degraded cases, counted: when a level's QP fails (out of iterations, or out of the cycle's
time budget), that level and those below keep the relaxation the higher level's x gives them,
or, for the first level, the x of the tasks under the never-relaxed rows alone
(``level_failures``: a relaxation, not the least one); when the torque limits cannot hold
with the contacts at all, they are relaxed first, before every user constraint
(``torque_relaxations``). Only when the equalities and friction cones alone fail is there no
relaxed solution.

How the peers do it: TSID's HQP levels above 0 are weighted costs, not constraints, and an
infeasible level 0 is a solver failure; PlaCo's soft constraints are weighted costs; mink's
limits are hard and an infeasible QP raises. A weighted sum of slacks (one QP) would trade a
higher level's violation against a lower one's by the ratio of their weights; the cascade does
not, at the price of one QP per level that needs it.
"""

from dataclasses import dataclass
from functools import partial

import numpy as np

from controller_pkg.qp.proxqp_solver import ProxQpSolver
from controller_pkg.qp.qp_problem import QpProblem

#: The torque rows' level when they cannot hold with the contacts: before every user level.
TORQUE_LAST_RESORT = 0.5
#: Marks a cascade whose never-relaxed rows could not hold.
HARD_SET_FAILED = "hard set failed"
#: Status of a cascade stopped by its time budget.
BUDGET_EXHAUSTED = "time budget exhausted"
#: Bounds at or beyond this magnitude are no bound (the builder's QP_INFINITY is 1e20).
BOUNDLESS = 1e19
#: Weight of the tasks' cost in the level QPs (it only keeps them strictly convex).
TASK_WEIGHT = 1e-6
#: A relaxed row's bound is moved by this fraction of its relaxation more (the last QP's
#: feasible set must not be a sliver: with relaxations of 1e4 and only the absolute tolerance,
#: ProxQP did not converge on it in 10 000 outer iterations).
RELATIVE_ROW_TOLERANCE = 1e-3
#: A row's gap after its level's QP below this fraction of the level's scale (the violation
#: its rows may reach, >= the row's norm) is taken for none: it is the shift that TASK_WEIGHT
#: and X_REGULARIZATION cause (about 1e-5 on unit rows).
ZERO_RELAXATION = 1e-4
#: Regularisation of x in the level QPs: the task cost times TASK_WEIGHT leaves eigenvalues of
#: 1e-12, and ProxQP took 35-70 iterations on such level QPs from a cold start against 25-35
#: with this (10-13 with 1e-4, but then the slacks grew by 10-17 %: 1-5 % here).
X_REGULARIZATION = 1e-6
#: Relative tolerance of the level QPs (their slacks reach 1e5: an absolute 1e-6 on their
#: gradient is beyond double precision's reach in a few iterations).
LEVEL_RELATIVE_TOLERANCE = 0.0
#: Slack added to a relaxed row's bound for the levels below it and the last QP, in units of
#: the normalised row (a distance in the decision space): the level's own solver tolerance.
ROW_TOLERANCE = 1e-5


@dataclass(frozen=True)
class Relaxed:
    """The relaxed solution of a cycle.

    Attributes:
        x: the solution of the last QP, shape (n,).
        relaxation: by how much x violates each row of the hard problem's C (of its row form,
            ``QpProblem.row_form``), in the row's units (0 where the row holds), shape (n_in,).
        levels: the priority levels that were solved.
        iterations: solver iterations over all the QPs.
    """

    x: np.ndarray
    relaxation: np.ndarray
    levels: tuple[int, ...]
    iterations: int


class LexicographicRelaxation:
    """The cascade of slack QPs for one QP layout (persistent, warm-started per level).

    Args:
        make_solver: a factory of the QP solver of each level (ProxQP with the controller's
            tolerance and iteration caps), called with ``eps_rel=LEVEL_RELATIVE_TOLERANCE``.
    """

    def __init__(self, make_solver):
        self._make_solver = partial(make_solver, eps_rel=LEVEL_RELATIVE_TOLERANCE)
        self._levels: dict[int, ProxQpSolver] = {}
        self._last = make_solver()
        self._hard_only = make_solver()
        self._layout = None
        #: cycles whose last QP (the tasks') failed: the last level's x was used
        self.task_stage_failures = 0
        #: level QPs that failed after a higher level was solved: its rows and those below were
        #: relaxed by what the higher level's x does to them
        self.level_failures = 0
        #: cycles whose torque limits had to be relaxed (they could not hold with the contacts)
        self.torque_relaxations = 0

    def reset(self) -> None:
        """Forget the warm starts."""
        for solver in (*self.solvers(), self._hard_only):
            solver.reset()

    def solvers(self):
        """The solver of each priority level, then the last QP's."""
        return (*self._levels.values(), self._last)

    def _prepare(self, problem: QpProblem) -> None:
        if self._layout == problem.layout:
            return
        self._layout = problem.layout
        hard = problem.layout.row_priorities().astype(float)
        soft_torque = hard.copy()
        try:
            soft_torque[problem.layout.rows("torque")] = TORQUE_LAST_RESORT
        except KeyError:  # no torque rows (x = [vdot, tau, f] keeps them as box rows of C)
            pass
        self._priorities = (hard, soft_torque)
        levels = sorted(set(soft_torque) - {0.0})
        self._levels = {p: self._make_solver() for p in levels}

    def solve(self, problem: QpProblem, before_each=None) -> Relaxed | str:
        """The relaxed solution of ``problem``, or the status text of the QP that failed.

        The torque limits are never relaxed, unless they cannot hold with the contacts at
        all (the first level's QP fails): then, as a last resort, they are relaxed first,
        before every user constraint, and the cycle is counted in ``torque_relaxations``.

        Args:
            problem: the hard QP (its rows' priorities are in its layout); the relaxation
                is of its row form (``QpProblem.row_form``), row by row.
            before_each: called before each solve with the solver, the QP's shape
                (n, n_eq, n_in) and the number of solves still to come, this one included (a
                time budget, :class:`~controller_pkg.qp.solve_budget.SolveBudget`); returns
                False to stop (the status is then ``BUDGET_EXHAUSTED``).
        """
        # per constraint row, with its priority: the folded rows unfolded (a relaxed cycle is
        # rare; its QPs are larger than the hard one anyway)
        problem = problem.row_form()
        self._prepare(problem)
        hard, soft_torque = self._priorities
        out = self._cascade(problem, hard, before_each)
        if isinstance(out, tuple) and np.array_equal(hard, soft_torque):
            return out[1]  # no torque rows to give way
        if isinstance(out, tuple):  # the hard set itself failed
            retry = self._cascade(problem, soft_torque, before_each)
            if isinstance(retry, Relaxed):
                self.torque_relaxations += 1
                return retry
            return out[1] if isinstance(retry, tuple) else retry
        return out

    def _hard_set_point(self, p: QpProblem, keep: np.ndarray) -> np.ndarray | None:
        """The tasks' optimum under the never-relaxed rows ``keep`` alone (None: no solution)."""
        sol = self._hard_only.solve_arrays(p.H, p.g, p.A, p.b, p.C[keep], p.l[keep], p.u[keep])
        return None if isinstance(sol, str) else sol.x

    def _cascade(self, problem: QpProblem, priority: np.ndarray, before_each):
        """Relaxed, a failure's status text, or (HARD_SET_FAILED, text).

        (HARD_SET_FAILED, text) when the first level failed or none could be solved: the rows
        of priority 0 cannot hold together.
        """
        self.priority = priority
        self.order = tuple(sorted(set(priority) - {0.0}))
        p = problem
        n = p.H.shape[0]
        C, l, u = p.C, p.l, p.u
        bounded = (l > -BOUNDLESS) | (u < BOUNDLESS)
        norm = np.linalg.norm(C, axis=1)
        norm[norm < 1e-9] = 1.0  # a zero row: its slack is in the row's units
        relax = np.zeros(C.shape[0])
        levels, iterations, x = [], 0, None
        n_eq = p.A.shape[0]
        for index, level in enumerate(self.order):
            # the bounded rows of the level and of the levels above: the shapes change with the
            # active set only, and each level's solver is warm-started while they do not
            # (every row, bounded or not, made the QPs twice as large: 1.1 ms a solve)
            rows = np.flatnonzero((self.priority == level) & bounded)
            if rows.size == 0:
                continue  # nothing to relax at this level
            keep = np.flatnonzero((self.priority < level) & bounded)
            m, k = rows.size, keep.size
            tol = np.where(self.priority[keep] > 0, ROW_TOLERANCE * norm[keep]
                           + RELATIVE_ROW_TOLERANCE * relax[keep], 0.0)
            # z = [x, s]: min |s|^2 / 2 + eps (x^T H x / 2 + g^T x), s one free slack per row
            Hz = np.zeros((n + m, n + m))
            Hz[:n, :n] = TASK_WEIGHT * p.H
            Hz[range(n), range(n)] += X_REGULARIZATION
            Hz[n:, n:] = np.eye(m)
            gz = np.concatenate([TASK_WEIGHT * p.g, np.zeros(m)])
            Az = np.hstack([p.A, np.zeros((p.A.shape[0], m))])
            Cz = np.zeros((k + m, n + m))
            Cz[:k, :n] = C[keep]
            # the level's rows scaled by the violation they may reach (at the last level's x,
            # or at 0): slacks of order 1, which the solver's absolute tolerance can meet
            x0 = np.zeros(n) if x is None else x
            c0 = C[rows] @ x0
            scale = norm[rows] * max(1.0, float(np.max(np.maximum(
                np.maximum(l[rows] - c0, c0 - u[rows]), 0.0) / norm[rows])))
            Cz[k:, :n] = C[rows] / scale[:, None]
            Cz[k:, n:] = np.eye(m)
            lz = np.concatenate([l[keep] - relax[keep] - tol, l[rows] / scale])
            uz = np.concatenate([u[keep] + relax[keep] + tol, u[rows] / scale])
            solver = self._levels[level]
            # the first level solved may take all that is left (without it there is nothing to
            # command); a later one shares it with those below and the last QP, and when it
            # gets none it degrades as a level out of iterations does
            remaining = 1 if x is None else len(self.order) - index + 1
            admitted = before_each is None or before_each(solver, (n + m, n_eq, k + m),
                                                          remaining)
            if not admitted and x is None:
                return BUDGET_EXHAUSTED
            sol = BUDGET_EXHAUSTED
            if admitted:
                sol = solver.solve_arrays(Hz, gz, Az, p.b, Cz, np.maximum(lz, -BOUNDLESS),
                                          np.minimum(uz, BOUNDLESS))
            failure = sol if isinstance(sol, str) else None
            if failure is None:
                # the relaxation is what x does to the rows, not what the slack says: a level
                # QP that met its tolerance on slacks of 1e5 may not have met it on x
                cx = C @ sol.x[:n]
                gap = np.maximum(np.maximum(l - cx, cx - u), 0.0)
                if np.any(gap[keep] > relax[keep] + 2 * tol + 1e-6 * norm[keep]):
                    failure = "inaccurate (a higher level's row moved)"
            if failure is not None:
                text = f"relaxation level {level:g}: {failure}"
                if x is None:
                    # the first level: its "level above" is the never-relaxed rows alone
                    if before_each is not None and not before_each(
                            self._hard_only, (n, n_eq, keep.size), 2):
                        return BUDGET_EXHAUSTED
                    x = self._hard_set_point(p, keep)
                    if x is None:
                        return HARD_SET_FAILED, text
                # the levels above hold as relaxed: this one and those below keep what the
                # last level's x does to them (a relaxation, not the least one)
                self.level_failures += 1
                cx = C @ x
                gap = np.maximum(np.maximum(l - cx, cx - u), 0.0)
                below = self.priority >= level
                relax[below] = np.where(bounded[below], gap[below], 0.0)
                break
            iterations += sol.iterations
            x = sol.x[:n]
            # below ZERO_RELAXATION of the level's scale, a gap is the regularisation's shift
            relax[rows] = np.where(gap[rows] > ZERO_RELAXATION * scale, gap[rows], 0.0)
            levels.append(level)
        # the last QP: the tasks' cost on the bounds moved by each row's relaxation (the rows
        # that hold keep their bounds: with nothing relaxed, it is the hard QP)
        soft = self.priority > 0
        tol = np.where(relax > 0, ROW_TOLERANCE * norm + RELATIVE_ROW_TOLERANCE * relax, 0.0)
        # (without time left, or when it fails, the last level's x: every row relaxed as it
        # should be, the tasks only as its regularisation allows)
        admitted = before_each is None or before_each(self._last, (n, n_eq, C.shape[0]), 1)
        if not admitted and x is None:
            return BUDGET_EXHAUSTED
        if admitted:
            sol = self._last.solve_arrays(p.H, p.g, p.A, p.b, C,
                                          np.maximum(l - relax - tol, -BOUNDLESS),
                                          np.minimum(u + relax + tol, BOUNDLESS))
            if not isinstance(sol, str):
                iterations += sol.iterations
                x = sol.x
            else:
                self.task_stage_failures += 1
        if x is None:
            return HARD_SET_FAILED, ("infeasible, and no row to relax: the equalities, "
                                     "friction cones and torque limits cannot hold together")
        cx = C @ x
        violation = np.maximum(np.maximum(l - cx, cx - u), 0.0)
        violation[~bounded | ~soft] = 0.0
        return Relaxed(x, violation, tuple(levels), iterations)
