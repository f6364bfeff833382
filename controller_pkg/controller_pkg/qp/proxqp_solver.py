"""ProxSuite's dense ProxQP, persistent and warm-started."""

import math
import time

import numpy as np

from controller_pkg.errors import ConfigurationError, InfeasibleQp
from controller_pkg.qp.proxsuite_build import proxsuite
from controller_pkg.qp.qp_problem import QpProblem
from controller_pkg.qp.qp_solver import QpSolution, QpSolver

_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_MAX_ITER = proxsuite.proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
_COLD_START = proxsuite.proxqp.InitialGuess.COLD_START_WITH_PREVIOUS_RESULT
_EQUALITY_GUESS = proxsuite.proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS


class ProxQpSolver(QpSolver):
    """One ``proxsuite.proxqp.dense.QP``, updated and warm-started every cycle.

    The solver is initialised (``init``, about 3 ms on JVRC-1) on the first solve, when the
    shapes (n, n_eq, n_in) change and after a failure; otherwise ``update`` + ``solve`` starts
    from the previous primal-dual solution (``COLD_START_WITH_PREVIOUS_RESULT``: its x, y, z,
    with the proximal parameters reset; a couple of iterations).

    The dense backend is fixed to PrimalDualLDLT. ProxSuite's ``Automatic`` choice switches to
    PrimalLDLT once there are many inequality rows for the size of x (e.g. joint position and
    velocity bounds of every joint: 200 rows for 62 unknowns), and PrimalLDLT warm-started
    from the previous result took about 3000 iterations (60 ms) a cycle on JVRC-1 where
    PrimalDualLDLT takes 1 to 9, with the same solution.

    The iterations are capped (outer ``max_iter`` times inner ``max_iter_in``): on JVRC-1 a
    warm-started cycle takes 1 to 10 iterations, while an infeasible problem (a bound of 1e6)
    ran 291 248 of them, 11 s, under ProxSuite's defaults (200 x 1500); with 20 x 10 it fails in
    about 12 ms and no feasible cycle of the benchmark hit the cap.

    Args:
        eps_abs: absolute tolerance on primal and dual residuals, > 0.
        eps_rel: relative tolerance (to the problem's data), >= 0; 0 for the hard QP, whose
            rows are of order 1-100; the relaxation's QPs carry slacks of up to 1e5 and
            cannot meet an absolute 1e-6 on their gradient.
        max_iter: outer (proximal) iteration limit, >= 1.
        max_iter_in: inner iteration limit per outer iteration, >= 1.
    """

    def __init__(self, eps_abs: float = 1e-6, max_iter: int = 20, max_iter_in: int = 10,
                 eps_rel: float = 0.0):
        if not (np.isfinite(eps_abs) and eps_abs > 0):
            raise ConfigurationError("qp.eps_abs", f"must be > 0, got {eps_abs}")
        if int(max_iter) < 1:
            raise ConfigurationError("qp.max_iter", f"must be >= 1, got {max_iter}")
        self.eps_abs = float(eps_abs)
        if not (np.isfinite(eps_rel) and eps_rel >= 0):
            raise ConfigurationError("qp.eps_rel", f"must be >= 0, got {eps_rel}")
        self.eps_rel = float(eps_rel)
        self.max_iter = int(max_iter)
        if int(max_iter_in) < 1:
            raise ConfigurationError("qp.max_iter_in", f"must be >= 1, got {max_iter_in}")
        self.max_iter_in = int(max_iter_in)
        self._cap = self.max_iter
        self._cap_in = self.max_iter_in
        self._qp = None
        self._shape = None
        #: number of (re)initialisations so far
        self.initialisations = 0
        #: inner and outer iterations and wall time [s] of the last solve, solved or not (a
        #: solve budget charges them)
        self.last_iterations = 0
        self.last_outer_iterations = 0
        self.last_solve_time = 0.0
        #: CPU time of the last solve (this thread's) [s]: the solver's work, without the
        #: time the process waited for a core
        self.last_solve_cpu = 0.0

    def reset(self) -> None:
        """See :meth:`QpSolver.reset`."""
        self._qp = None
        self._shape = None

    def will_initialise(self, shape: tuple[int, int, int]) -> bool:
        """Whether a solve of a QP of ``shape`` (n, n_eq, n_in) initialises the solver."""
        return self._qp is None or tuple(shape) != self._shape

    def set_outer_cap(self, max_iter: int, max_iter_in: int | None = None) -> None:
        """Cap the next solves' iterations (a time budget's share).

        Outer at ``max_iter`` (>= 1) and, if given, inner per outer at ``max_iter_in`` (at most
        the solver's own); None: the solver's own inner cap.
        """
        self._cap = max(1, min(int(max_iter), self.max_iter))
        self._cap_in = self.max_iter_in if max_iter_in is None else \
            max(1, min(int(max_iter_in), self.max_iter_in))
        if self._qp is not None:
            self._qp.settings.max_iter = self._cap
            self._qp.settings.max_iter_in = self._cap_in

    def _init(self, H, g, A, b, C, l, u) -> None:
        shape = (H.shape[0], A.shape[0], C.shape[0])
        qp = proxsuite.proxqp.dense.QP(*shape,
                                       dense_backend=proxsuite.proxqp.dense.DenseBackend.PrimalDualLDLT)
        qp.settings.eps_abs = self.eps_abs
        qp.settings.eps_rel = self.eps_rel
        qp.settings.max_iter = self._cap
        qp.settings.max_iter_in = self._cap_in
        qp.settings.verbose = False
        # The first solve after init starts from the equality-constrained guess: "previous
        # result" would be the results' uninitialised memory, and two runs of one lockstep
        # scenario then differed from their first command (by 1e-22 rad, growing).
        qp.settings.initial_guess = _EQUALITY_GUESS
        qp.init(H, g, A, b, C, l, u)
        self._qp, self._shape = qp, shape
        self.initialisations += 1

    def solve_arrays(self, H, g, A, b, C, l, u) -> QpSolution | str:
        """Solve the QP given as arrays: its solution, or the status text when not solved.

        The solver is reset after a failure (the next solve initialises it), except when it
        ran out of iterations with a finite iterate.
        """
        t0, c0 = time.perf_counter(), time.thread_time()
        shape = (H.shape[0], A.shape[0], C.shape[0])
        reinit = self._qp is None or shape != self._shape
        if reinit:
            self._init(H, g, A, b, C, l, u)
        else:
            self._qp.update(H, g, A, b, C, l, u)
        self._qp.solve()
        if reinit:
            # from now on the previous primal-dual solution, with fresh proximal parameters:
            # after a hard cycle (an activation, a cap hit) the ones it left behind made the
            # next cycles crawl (relative-velocity rows: median 25 iterations against 1-2)
            self._qp.settings.initial_guess = _COLD_START
        res = self._qp.results
        info = res.info
        status = info.status
        x = res.x
        self.last_iterations = iterations = int(info.iter)
        self.last_outer_iterations = int(info.iter_ext)
        self.last_solve_time = time.perf_counter() - t0
        self.last_solve_cpu = time.thread_time() - c0
        # a NaN or Inf makes the sum non-finite (cheaper than np.isfinite(x).all())
        finite = math.isfinite(x.sum())
        if status != _SOLVED or not finite:
            # stopped by its iteration cap (a time budget's share), the iterate is kept: the
            # next solve continues from it instead of initialising again (about 40 iterations
            # and 1 ms from cold on JVRC-1), so a hard cycle's work carries over
            if status != _MAX_ITER or not finite:
                self.reset()
            return str(status)
        return QpSolution(x.copy(), str(status), iterations, reinit)

    def solve(self, problem: QpProblem) -> QpSolution:
        """See :meth:`QpSolver.solve`."""
        p = problem
        sol = self.solve_arrays(p.H, p.g, p.A, p.b, p.C, p.l, p.u)
        if isinstance(sol, str):
            raise InfeasibleQp(problem.copy(), sol)
        return sol
