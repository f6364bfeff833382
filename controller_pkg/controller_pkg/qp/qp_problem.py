"""The QP of one control cycle, as a plain value."""

from dataclasses import dataclass, replace

import numpy as np

from controller_pkg.fast_init import fast_init
from controller_pkg.qp.column_fold import ColumnFold

#: What stands for an infinite bound in C's rows (ProxSuite is given finite numbers).
QP_INFINITY = 1e20


@dataclass(frozen=True)
class QpLayout:
    """Where things are in the decision vector and in the rows of a :class:`QpProblem`.

    Attributes:
        nv: number of accelerations (vdot comes first in x).
        n_tau: number of actuated joints.
        n_forces: number of contact force components (last in x).
        torque_in_decision: True for x = [vdot, tau, f]; False for x = [vdot, f], tau
            eliminated (the EoM's 6 floating-base rows are the equality, the actuated rows
            give tau, whose bounds become rows of C).
        eq_blocks: (name, start, stop) of the row blocks of A, in order.
        in_blocks: (name, start, stop) of the row blocks of C, in order.
        in_priorities: priority of each block of ``in_blocks`` when the QP is relaxed: 0 for
            rows never relaxed (friction cones), 1 most important (the folded rows' block:
            the highest of its rows'; the relaxation works on the row form).
        fold: when rows that select one entry of x were folded (the last block of C, named
            ``FOLDED_BLOCK``), where they came from and the row form's layout; None: C is
            the row form.
    """

    nv: int
    n_tau: int
    n_forces: int
    torque_in_decision: bool
    eq_blocks: tuple[tuple[str, int, int], ...]
    in_blocks: tuple[tuple[str, int, int], ...]
    in_priorities: tuple[int, ...] = ()
    fold: ColumnFold | None = None

    @property
    def row_layout(self) -> "QpLayout":
        """The layout of the row form (every constraint's rows in C): this one when unfolded."""
        return self if self.fold is None else self.fold.row_layout

    def row_priorities(self) -> np.ndarray:
        """Priority of every row of C, shape (n_in,)."""
        out = np.zeros(self.in_blocks[-1][2] if self.in_blocks else 0, dtype=int)
        for (_, start, stop), level in zip(self.in_blocks, self.in_priorities, strict=True):
            out[start:stop] = level
        return out

    @property
    def n(self) -> int:
        """Size of the decision vector."""
        return self.nv + (self.n_tau if self.torque_in_decision else 0) + self.n_forces

    @property
    def force_slice(self) -> slice:
        """Slice of the contact forces in x."""
        return slice(self.n - self.n_forces, self.n)

    def rows(self, name: str, inequality: bool = True) -> slice:
        """Slice of the rows of block ``name`` in C (or in A when ``inequality`` is False)."""
        for block, start, stop in self.in_blocks if inequality else self.eq_blocks:
            if block == name:
                return slice(start, stop)
        raise KeyError(name)


@fast_init
@dataclass(frozen=True)
class QpProblem:
    r"""One QP, in ProxSuite's form.

    .. math:: \min_x \tfrac12 x^T H x + g^T x \quad \text{s.t.} \quad A x = b, \quad
        l \leq C x \leq u

    The arrays belong to the :class:`~controller_pkg.qp.QpBuilder` that made them and are
    overwritten by its next ``build``: :meth:`copy` to keep one.

    Attributes:
        H: Hessian, shape (n, n).
        g: linear cost, shape (n,).
        A: equality matrix, shape (n_eq, n).
        b: equality right-hand side, shape (n_eq,).
        C: inequality matrix, shape (n_in, n).
        l: lower bounds, shape (n_in,) (a large negative number where unbounded).
        u: upper bounds, shape (n_in,) (a large positive number where unbounded).
        torque_map: tau = torque_map @ x + torque_offset, shape (n_tau, n).
        torque_offset: shape (n_tau,).
        layout: where things are.
        constraint_rows: per constraint of the controller, (ConstraintRows, FormulationRows)
            evaluated for this QP.
        selected_lower: with ``layout.fold``, the lower bound of each folded row as the
            builder wrote it in the row form, shape (m,); None otherwise.
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    torque_map: np.ndarray
    torque_offset: np.ndarray
    layout: QpLayout
    constraint_rows: tuple = ()
    selected_lower: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        """(n, n_eq, n_in): the solver is re-initialised when this changes."""
        return self.H.shape[0], self.A.shape[0], self.C.shape[0]

    def copy(self) -> "QpProblem":
        """A copy that owns its arrays."""
        arrays = ("H", "g", "A", "b", "C", "l", "u", "torque_map", "torque_offset")
        if self.selected_lower is not None:
            arrays += ("selected_lower",)
        return replace(self, **{k: getattr(self, k).copy() for k in arrays})

    def row_form(self) -> "QpProblem":
        """The same QP with every constraint's rows in C (``layout.row_layout``), unfolded.

        Itself when nothing was folded; otherwise a new problem owning its C, l, u (the other
        arrays are shared).
        """
        fold = self.layout.fold
        if fold is None:
            return self
        C, l, u = fold.row_form(self.C, self.l, self.u, self.selected_lower, QP_INFINITY)
        return replace(self, C=C, l=l, u=u, layout=fold.row_layout, selected_lower=None)

    def split(self, x: np.ndarray):
        """(vdot (nv,), tau (n_tau,), f (n_forces,)) of a solution x."""
        lay = self.layout
        return x[:lay.nv], self.torque_map @ x + self.torque_offset, x[lay.force_slice]
