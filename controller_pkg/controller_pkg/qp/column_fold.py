r"""Constraint rows that select one entry of x each, folded into one two-sided row per entry.

The rows of a geometry with a :class:`~controller_pkg.constraints.constraint.ColumnSelection`
(joint position and velocity bounds: a lower and an upper row per joint, both one-sided) are
bounds on single entries of x. All such rows of all such constraints on one entry j become one
row of C:

.. math:: c_i\, x_j \geq \text{lower}_i \ (i \in I_j) \iff
    \max_{i \in I_j,\, c_i > 0} \frac{\text{lower}_i}{c_i} \;\leq\; x_j \;\leq\;
    \min_{i \in I_j,\, c_i < 0} \frac{\text{lower}_i}{c_i}

The same feasible set with half the rows for the default joint limits (on JVRC-1: 32 rows
instead of 64, and the IV-A closed loop's ProxQP solves 0.86-0.88x as long, with solutions
equal to 1e-15; ProxQP's own box constraints gave 0.88-0.90x and moved the solution by 6e-6:
``tests/bench/bench_box_constraints.py``). The solver sees the folded QP; whatever reasons per
constraint row (the lexicographic relaxation and its priorities, the rows relaxed that the
constraint states report) works on the row form, :meth:`ColumnFold.row_form`, the QP as it
was before the fold (every constraint's rows in the builder's order).
"""

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class ColumnFold:
    """Where the folded rows came from (part of a :class:`~controller_pkg.qp.QpLayout`).

    Row indices are of the row form's C unless said otherwise; the folded rows are the last
    block of the folded C, rows ``start`` to ``start + len(columns)``.

    Attributes:
        start: first folded row of the folded C.
        columns: the entry of x each folded row bounds, (k,).
        kept_rows: the row-form row of each row of the folded C before ``start``.
        rows: the row-form rows of the folded constraints, in the builder's order, (m,).
        targets: the folded row (0 to k-1) each of ``rows`` went into, (m,).
        coefficients: c_i of each of ``rows`` (its Jacobian is c_i times a unit row), (m,).
        row_layout: the layout of the row form.
    """

    start: int
    columns: tuple[int, ...]
    kept_rows: tuple[int, ...]
    rows: tuple[int, ...]
    targets: tuple[int, ...]
    coefficients: tuple[float, ...]
    row_layout: "QpLayout"  # noqa: F821 - qp_problem's, which imports this module

    @cached_property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(columns, kept_rows, rows, targets, coefficients) as arrays, made once."""
        ints = (np.asarray(v, dtype=np.intp) for v in
                (self.columns, self.kept_rows, self.rows, self.targets))
        return (*ints, np.asarray(self.coefficients, dtype=float))

    def row_form(self, C: np.ndarray, l: np.ndarray, u: np.ndarray, selected_lower: np.ndarray,
                 infinity: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(C, l, u) of the row form, from the folded ones and the folded rows' lower bounds.

        Args:
            C: the folded QP's inequality matrix, shape (start + k, n).
            l: its lower bounds, shape (start + k,).
            u: its upper bounds, shape (start + k,).
            selected_lower: the lower bound of each of ``rows`` as the builder wrote it,
                shape (m,) (``u`` of those rows is ``infinity``: they are one-sided).
            infinity: what stands for an infinite bound.
        """
        columns, kept, rows, targets, coefficients = self.arrays
        n_in = len(kept) + len(rows)
        Cr = np.zeros((n_in, C.shape[1]))
        lr, ur = np.full(n_in, -infinity), np.full(n_in, infinity)
        Cr[kept], lr[kept], ur[kept] = C[:self.start], l[:self.start], u[:self.start]
        Cr[rows, columns[targets]] = coefficients
        lr[rows] = selected_lower
        return Cr, lr, ur
