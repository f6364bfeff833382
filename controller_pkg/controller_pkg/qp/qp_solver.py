"""Base of QP solvers: own the warm start, re-initialise only when shapes change."""

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from controller_pkg.fast_init import fast_init
from controller_pkg.qp.qp_problem import QpProblem


@fast_init
@dataclass(frozen=True)
class QpSolution:
    """A solved QP.

    Attributes:
        x: the solution, shape (n,).
        status: the solver's status text.
        iterations: solver iterations.
        reinitialised: whether the solver was (re)initialised for this solve.
        relaxation: when the hard QP had no solution, by how much x violates each row of C
            in the problem's row form (``QpProblem.row_form``: folded rows unfolded), in row
            units (0 where it holds), shape (n_in,); None when the hard QP was solved.
    """

    x: np.ndarray
    status: str
    iterations: int
    reinitialised: bool
    relaxation: np.ndarray | None = None


class QpSolver(ABC):
    """A persistent QP solver.

    ``solve`` raises ``InfeasibleQp`` (carrying a copy of the problem) when no solution is found.
    """

    @abstractmethod
    def solve(self, problem: QpProblem) -> QpSolution:
        """Solve ``problem``, warm-started from the previous solution when shapes match."""

    @abstractmethod
    def reset(self) -> None:
        """Forget the warm start: the next solve initialises the solver."""
