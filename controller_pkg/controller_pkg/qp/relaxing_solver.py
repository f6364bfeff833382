"""The controller's QP solver: the hard QP first, its relaxation when it has none, in a budget."""

import time

import numpy as np

from controller_pkg.errors import ConfigurationError, InfeasibleQp
from controller_pkg.qp.lexicographic_relaxation import LexicographicRelaxation
from controller_pkg.qp.proxqp_solver import ProxQpSolver
from controller_pkg.qp.qp_problem import QpProblem
from controller_pkg.qp.qp_solver import QpSolution, QpSolver

#: Status text of a cycle whose constraints were relaxed.
RELAXED = "relaxed"
#: A row counts as relaxed above this violation [row units].
RELAXED_ROW = 1e-6


class RelaxingSolver(QpSolver):
    """Always solvable, in bounded time: ProxQP on the hard QP, then its relaxation.

    Each :meth:`solve`:

    1. the hard QP (every constraint as given), unless a recent cycle needed the relaxation;
    2. when it has no solution (infeasible, or out of iterations), the lexicographic relaxation
       (:mod:`~controller_pkg.qp.lexicographic_relaxation`): user constraints relaxed by
       priority, never the dynamics, contacts, friction cones or torque limits. Its solution
       is returned with the rows' violations (``QpSolution.relaxation``, status "relaxed").
       While the relaxation is needed, the next cycles start with it (a failing hard attempt
       costs its whole iteration cap); after ``settle_cycles`` cycles in a row with nothing
       relaxed, the hard QP is tried again.

    Time budget: every solve's outer iterations are capped so that, at the measured time per
    iteration, the cycle's solves end within ``time_budget`` seconds (the hard attempt gets
    ``hard_share`` of it); a solve left with no time fails ("time budget exhausted") and
    :class:`InfeasibleQp` is raised: the controller holds. The cap is a prediction: a solve can
    overrun it by about one outer iteration (``max_iter_in`` inner ones).

    Args:
        make_solver: factory of the ProxQP solvers (tolerance, iteration caps).
        relax: False to disable the relaxation (then a hard failure raises).
        time_budget: [s] for the whole cycle's solves, > 0; None: no budget (the caps alone).
        hard_share: fraction of the budget for the hard attempt, in (0, 1].
        settle_cycles: cycles with nothing relaxed before the hard QP is tried again, >= 1.
    """

    def __init__(self, make_solver=ProxQpSolver, *, relax: bool = True,
                 time_budget: float | None = None, hard_share: float = 0.5,
                 settle_cycles: int = 20):
        if time_budget is not None and not (np.isfinite(time_budget) and time_budget > 0):
            raise ConfigurationError("qp.time_budget", f"must be > 0 [s], got {time_budget}")
        if not 0 < hard_share <= 1:
            raise ConfigurationError("qp.hard_share", f"must be in (0, 1], got {hard_share}")
        if int(settle_cycles) < 1:
            raise ConfigurationError("qp.settle_cycles", f"must be >= 1, got {settle_cycles}")
        self.hard = make_solver()
        self.relaxation = LexicographicRelaxation(make_solver) if relax else None
        self.time_budget = time_budget
        self.hard_share = float(hard_share)
        self.settle_cycles = int(settle_cycles)
        self._iteration_time: dict[int, float] = {}
        self._relaxing = 0  # cycles left before the hard QP is tried again
        #: cumulative counts: cycles relaxed, hard attempts that failed, budget exhaustions
        self.relaxed_cycles = 0
        self.hard_failures = 0
        self.budget_exhausted = 0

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

    def _timed(self, solver: ProxQpSolver, t_start: float, share: float):
        """Cap ``solver`` to the budget left; False when there is none."""
        if self.time_budget is None:
            return True
        left = share * self.time_budget - (time.perf_counter() - t_start)
        per_iteration = self._iteration_time.get(id(solver))
        per_outer = 0.0 if per_iteration is None else per_iteration * solver.max_iter_in
        if left <= 0.5 * per_outer:
            self.budget_exhausted += 1
            return False
        if per_iteration is not None:  # nothing measured yet: the iteration caps alone
            solver.set_outer_cap(int(left / per_outer))
        return True

    def _measure(self, solver: ProxQpSolver, elapsed: float, iterations: int) -> None:
        """Update the time per inner iteration (solves of fewer than 5: mostly set-up time)."""
        if iterations >= 5:
            old = self._iteration_time.get(id(solver), elapsed / iterations)
            self._iteration_time[id(solver)] = 0.9 * old + 0.1 * elapsed / iterations

    def solve(self, problem: QpProblem) -> QpSolution:
        """See :meth:`QpSolver.solve`; raises InfeasibleQp when even the relaxation fails."""
        t_start = time.perf_counter()
        status = "hard QP skipped: relaxing"
        if self._relaxing == 0 or self.relaxation is None:
            p = problem
            if self._timed(self.hard, t_start, self.hard_share):
                sol = self.hard.solve_arrays(p.H, p.g, p.A, p.b, p.C, p.l, p.u)
                t = time.perf_counter() - t_start
                if not isinstance(sol, str):
                    if not sol.reinitialised:
                        self._measure(self.hard, t, sol.iterations)
                    return sol
                self.hard_failures += 1
                status = sol
            else:
                status = "time budget exhausted"
            if self.relaxation is None:
                raise InfeasibleQp(problem.copy(), status)

        def before_each(solver):
            return self._timed(solver, t_start, 1.0)

        t0 = time.perf_counter()
        relaxed = self.relaxation.solve(problem, before_each)
        if isinstance(relaxed, str):
            self._relaxing = self.settle_cycles
            raise InfeasibleQp(problem.copy(), f"{status}; then {relaxed}")
        n_solves = len(relaxed.levels) + 1
        for solver in self.relaxation.solvers():
            self._measure(solver, (time.perf_counter() - t0) / n_solves,
                          relaxed.iterations // n_solves)
        if np.any(relaxed.relaxation > RELAXED_ROW):
            self.relaxed_cycles += 1
            self._relaxing = self.settle_cycles
            text = RELAXED
        else:
            self._relaxing = max(0, self._relaxing - 1)
            text = "solved (by the relaxation: nothing relaxed)"
        return QpSolution(relaxed.x, text, relaxed.iterations, False, relaxed.relaxation)
