"""The controller's QP solver: the hard QP first, its relaxation when it has none, in a budget."""

import numpy as np

from controller_pkg.errors import ConfigurationError, InfeasibleQp, SolveBudgetExhausted
from controller_pkg.qp.lexicographic_relaxation import BUDGET_EXHAUSTED, LexicographicRelaxation
from controller_pkg.qp.proxqp_solver import ProxQpSolver
from controller_pkg.qp.qp_problem import QpProblem
from controller_pkg.qp.qp_solver import QpSolution, QpSolver
from controller_pkg.qp.solve_budget import SolveBudget

#: Status text of a cycle whose constraints were relaxed.
RELAXED = "relaxed"
#: A row counts as relaxed above this violation [row units].
RELAXED_ROW = 1e-6
#: Share of the budget a cold hard QP may spend (its initialisation and some 40 iterations).
COLD_HARD_SHARE = 0.75


class RelaxingSolver(QpSolver):
    """Always solvable, in bounded time: ProxQP on the hard QP, then its relaxation.

    Each :meth:`solve`:

    1. the hard QP (every constraint as given), unless a recent cycle needed the relaxation;
    2. when it has no solution (infeasible, or out of iterations), the lexicographic relaxation
       (:mod:`~controller_pkg.qp.lexicographic_relaxation`): user constraints relaxed by
       priority, never the dynamics, contacts, friction cones or torque limits. Its solution
       is returned with the rows' violations (``QpSolution.relaxation``, status "relaxed").
       While the relaxation is needed, the next cycles start with it (a failing hard attempt
       costs its whole iteration cap); the hard QP is tried again after ``settle_cycles``
       cycles, relaxed or not: a cascade on a feasible problem reports slacks of the order of
       its task weight times the rows' multipliers (0.5-2 % of a CoM row's 1 m/s^2 against a
       reaching hand), so waiting for a cycle with nothing relaxed kept a run relaxed to its
       end after one hard attempt out of iterations (com_polygon_moving_004: 655 cycles).

    Budget (:class:`~controller_pkg.qp.solve_budget.SolveBudget`): the cycle's solves share
    one budget; the hard attempt may spend ``hard_share`` of it (``COLD_HARD_SHARE`` when
    its solver is cold), the relaxation's solves what is left. Each solve's outer iterations
    are capped to its part (by the deterministic cost model, and by the wall clock in real
    time). A solve that cannot be started is counted (``budget_exhausted``); a relaxation
    level after the first then degrades as one out of iterations does (the levels solved
    stand), otherwise the cycle fails ("time budget exhausted"): :class:`SolveBudgetExhausted`
    (an :class:`InfeasibleQp`) is raised and the controller holds its last command.

    Args:
        make_solver: factory of the ProxQP solvers (tolerance, iteration caps).
        relax: False to disable the relaxation (then a hard failure raises).
        budget: the cycle's solve budget; None: the iteration caps alone.
        hard_share: fraction of the budget for the hard attempt, in (0, 1].
        settle_cycles: cycles with nothing relaxed before the hard QP is tried again, >= 1.
    """

    def __init__(self, make_solver=ProxQpSolver, *, relax: bool = True,
                 budget: SolveBudget | None = None, hard_share: float = 0.6,
                 settle_cycles: int = 20):
        if not 0 < hard_share <= 1:
            raise ConfigurationError("qp.hard_share", f"must be in (0, 1], got {hard_share}")
        if int(settle_cycles) < 1:
            raise ConfigurationError("qp.settle_cycles", f"must be >= 1, got {settle_cycles}")
        self.hard = make_solver()
        self.relaxation = LexicographicRelaxation(make_solver) if relax else None
        self.budget = budget
        self.hard_share = float(hard_share)
        self.settle_cycles = int(settle_cycles)
        self._relaxing = 0  # cycles left before the hard QP is tried again
        self._after_relaxation = False  # the last cycle was answered by the relaxation
        #: cumulative counts: cycles relaxed, hard attempts that failed
        self.relaxed_cycles = 0
        self.hard_failures = 0

    @property
    def budget_exhausted(self) -> int:
        """Solves not started because the cycle's budget was spent (cumulative)."""
        return 0 if self.budget is None else self.budget.exhausted

    @property
    def degraded(self) -> dict[str, int]:
        """Counts of the relaxation's degraded cases (see ``lexicographic_relaxation``)."""
        r = self.relaxation
        if r is None:
            return {}
        return {"level_failures": r.level_failures, "torque_relaxations": r.torque_relaxations,
                "task_stage_failures": r.task_stage_failures}

    @property
    def initialisations(self) -> int:
        """(Re)initialisations of the hard QP's solver."""
        return self.hard.initialisations

    def reset(self) -> None:
        """See :meth:`QpSolver.reset`."""
        self.hard.reset()
        if self.relaxation is not None:
            self.relaxation.reset()
        self._relaxing = 0
        self._after_relaxation = False

    def _admit(self, solver, shape, share: float, remaining: int = 1,
               strict: bool = False) -> bool:
        return self.budget is None or self.budget.admit(solver, shape, share, remaining,
                                                        strict)

    def solve(self, problem: QpProblem) -> QpSolution:
        """See :meth:`QpSolver.solve`; raises InfeasibleQp when even the relaxation fails."""
        if self.budget is not None:
            self.budget.start()
        status = "hard QP skipped: relaxing"
        hard_tried = self._relaxing == 0 or self.relaxation is None
        if hard_tried:
            p = problem
            shape = (p.H.shape[0], p.A.shape[0], p.C.shape[0])
            # cold (first cycle, reset, new shapes), the hard QP needs its initialisation and
            # tens of iterations (about 40 on JVRC-1): it may use most of the budget, the rest
            # left for a (cold) relaxation
            share = COLD_HARD_SHARE if self.hard.will_initialise(shape) else self.hard_share
            # tried again after relaxed cycles, the hard QP is a guess that often fails: it
            # must not overrun its share (predicted at the inner cap; a hard retry that did,
            # 20 cycles apart, made the worst cycles of the incompatible class, 10 ms)
            if self._admit(self.hard, shape, share, strict=self._after_relaxation):
                sol = self.hard.solve_arrays(p.H, p.g, p.A, p.b, p.C, p.l, p.u)
                if not isinstance(sol, str):
                    self._after_relaxation = False
                    return sol
                self.hard_failures += 1
                status = sol
                if self.budget is not None:  # what is left of the budget is the relaxation's
                    self.budget.close_share(share)
            else:
                status = BUDGET_EXHAUSTED
            if self.relaxation is None:
                error = SolveBudgetExhausted if status == BUDGET_EXHAUSTED else InfeasibleQp
                raise error(problem.copy(), status)

        def before_each(solver, shape, remaining):
            return self._admit(solver, shape, 1.0, remaining)

        relaxed = self.relaxation.solve(problem, before_each)
        if isinstance(relaxed, str):
            self._relaxing = self.settle_cycles
            error = SolveBudgetExhausted if relaxed == BUDGET_EXHAUSTED else InfeasibleQp
            raise error(problem.copy(), f"{status}; then {relaxed}")
        # a hard QP tried after rows were relaxed is a guess; after "nothing relaxed" (the hard
        # one only ran out of its share) it is not
        self._after_relaxation = bool(np.any(relaxed.relaxation > RELAXED_ROW))
        if self._after_relaxation:
            self.relaxed_cycles += 1
            self._relaxing = self.settle_cycles if hard_tried else self._relaxing - 1
            text = RELAXED
        else:
            self._relaxing = max(0, self._relaxing - 1)
            text = "solved (by the relaxation: nothing relaxed)"
        return QpSolution(relaxed.x, text, relaxed.iterations, False, relaxed.relaxation)
