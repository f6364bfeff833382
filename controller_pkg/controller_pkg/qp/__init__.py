r"""The QP of one control cycle: build it (a plain value), then solve it (warm-started).

.. math:: \min_x \tfrac12 x^T H x + g^T x \quad \text{s.t.} \quad A x = b, \quad
    l \leq C x \leq u
"""

from controller_pkg.qp.constraint_pair import ConstraintPair
from controller_pkg.qp.proxqp_solver import ProxQpSolver
from controller_pkg.qp.qp_builder import QP_INFINITY, QpBuilder
from controller_pkg.qp.qp_problem import QpLayout, QpProblem
from controller_pkg.qp.qp_solver import QpSolution, QpSolver

__all__ = [
    "QP_INFINITY",
    "ConstraintPair",
    "ProxQpSolver",
    "QpBuilder",
    "QpLayout",
    "QpProblem",
    "QpSolution",
    "QpSolver",
]
