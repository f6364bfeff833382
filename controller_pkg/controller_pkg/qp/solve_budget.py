r"""The time the QP solves of one cycle may take: a deterministic cost model, and the wall clock.

A ProxQP solve cannot be interrupted, so the budget is kept by capping each solve's outer
iterations before it starts, to what is left. What a solve costs is predicted from the size of
its constraint matrix, :math:`s = (n_{eq} + n_{in})\,n` (rows x columns):

.. math:: c = c_{fixed}\,s + c_{iter}\,s\,i, \qquad
    c_{fixed} = \begin{cases} c_{init} & \text{the solver is (re)initialised} \\
    c_{setup} & \text{else (update + warm start)} \end{cases}

with :math:`i` its inner iterations (``inner_per_outer`` per outer one predicted, at most
``max_iter_in + 1``). The prediction depends on shapes and iteration counts only, never on
the clock, so a lockstep run gives the same commands however loaded the machine is. Each solve
is charged what it did (its iterations), and the cycle's later solves (the relaxation's
levels) share what is left. The default costs (:class:`SolveCosts`) were measured with ProxQP
dense on JVRC-1's QPs on a 2-core machine under a load of 4-6
(``tests/bench/bench_solve_budget.py`` prints them): an inner iteration 5-7 ns per element
(30-40 us for JVRC-1's hard QP, up to 80 us when several active-set changes fall in one), an
update + solve set-up 12-28 ns, an initialisation about 90 ns (0.5-0.9 ms).

In real time (``wall_clock``) the wall clock caps too: the same prediction, scaled by how much
slower than predicted the last solves' CPU time ran (the machine's speed under its load), against
the wall time elapsed since the cycle started. The slowdown is learnt from CPU time, not wall
time: a solve preempted for milliseconds (which no cap can prevent) said nothing about the speed
of the next ones, and learnt from its wall time it shrank their caps for tens of cycles (a
real-time IV-A run held a command at an activation that way, the hard QP capped short of the
iterations it needed). The cap is a prediction: a solve can overrun it by about one
outer iteration, or by its outer iterations taking more inner ones than predicted (at most
``(max_iter_in + 1) / inner_per_outer`` times its part; the later solves of the cycle are
charged what it really did). A solve that cannot get one outer iteration is not started
(``exhausted``), and the learnt slowdown decays towards 1, so solves are tried again as the
load falls.
"""

import math
import time
from dataclasses import dataclass

from controller_pkg.errors import ConfigurationError

#: Bounds of the learnt slowdown (measured / predicted wall time of a solve).
SLOWDOWN_RANGE = (0.25, 20.0)
#: Weight of the last solve in the learnt slowdown.
SLOWDOWN_RATE = 0.2


@dataclass(frozen=True)
class SolveCosts:
    """Predicted cost of a ProxQP solve per element of its constraint matrix, in [s].

    Attributes:
        init: an initialisation (factorisation from scratch) and its first solve's set-up.
        setup: the update and set-up of a warm-started solve.
        iteration: one inner iteration.
        inner_per_outer: inner iterations an outer one is predicted to take (not per
            element). Measured 2-5 on JVRC-1's hard cycles (up to ``max_iter_in + 1`` = 11
            by the cap): predicting the cap's 11 capped a recovery's hard QP at 6 outer
            iterations where it needed 12, and the robot fell (``tests/faults``).
    """

    init: float = 9e-8
    setup: float = 2e-8
    iteration: float = 5e-9
    inner_per_outer: float = 4.0


class SolveBudget:
    """The cycle's solve time: :meth:`start` each cycle, :meth:`admit` before each solve.

    Args:
        seconds: [s] for all the solves of a cycle, > 0.
        wall_clock: also cap by the wall clock (real-time operation; off in lockstep, where
            it would make the commands depend on the machine's load).
        costs: the cost model.
    """

    def __init__(self, seconds: float, *, wall_clock: bool, costs: SolveCosts = SolveCosts()):
        if not (math.isfinite(seconds) and seconds > 0):
            raise ConfigurationError("qp.time_budget", f"must be > 0 [s], got {seconds}")
        self.seconds = float(seconds)
        self.wall_clock = bool(wall_clock)
        self.costs = costs
        self.slowdown = 1.0
        #: solves not started because the budget was spent
        self.exhausted = 0
        self._spent = 0.0
        self._t0 = time.perf_counter()
        self._pending = None

    @property
    def spent(self) -> float:
        """Predicted cost of the cycle's solves so far [s] (the last one once charged)."""
        self._settle()
        return self._spent

    def start(self) -> None:
        """A new cycle: nothing spent."""
        self._settle()
        self._spent = 0.0
        self._t0 = time.perf_counter()

    def close_share(self, share: float) -> None:
        """Charge what was spent so far at most ``share`` of the budget.

        A solve that overran its prediction (its outer iterations took more inner ones than
        predicted) then takes its overrun from its own part, not from the solves after it
        (the wall clock, in real time, still counts the time it really took).
        """
        self._settle()
        self._spent = min(self._spent, share * self.seconds)

    def admit(self, solver, shape: tuple[int, int, int], share: float = 1.0,
              remaining: int = 1, strict: bool = False) -> bool:
        """Cap ``solver``'s outer iterations for a solve of ``shape``; False: no time left.

        Args:
            solver: a :class:`~controller_pkg.qp.proxqp_solver.ProxQpSolver`.
            shape: (n, n_eq, n_in) of the QP it is about to solve.
            share: the fraction of the budget spent by the end of this solve, in (0, 1].
            remaining: solves still to come this cycle, this one included (>= 1): this one
                gets an equal part of what is left.
            strict: cap the inner iterations at the prediction (``inner_per_outer``, at
                most ``max_iter_in``) and predict every outer one at that cap + 1, for a
                speculative solve that must not overrun its part.
        """
        self._settle()
        n, n_eq, n_in = shape
        size = float((n_eq + n_in) * n)
        c = self.costs
        fixed = (c.init if solver.will_initialise(shape) else c.setup) * size
        # strict: the inner iterations are capped at the prediction, so an outer one cannot
        # take more (at ProxQP's own inner cap, 11, the hard retries after relaxed cycles got 5
        # outer iterations, too few: they failed where they took 1-4 inner ones per outer)
        if strict:
            inner_cap = min(math.ceil(c.inner_per_outer), solver.max_iter_in)
            inner = inner_cap + 1
        else:
            inner_cap, inner = None, min(c.inner_per_outer, solver.max_iter_in + 1)
        per_outer = c.iteration * size * inner
        left = (share * self.seconds - self._spent) / max(1, remaining)
        outer = math.floor((left - fixed) / per_outer)
        if self.wall_clock:
            left_wall = (share * self.seconds - (time.perf_counter() - self._t0)) / max(
                1, remaining)
            outer = min(outer, math.floor((left_wall - self.slowdown * fixed)
                                          / (self.slowdown * per_outer)))
        if outer < 1:
            self.exhausted += 1
            # a refused solve measures nothing: without this the slowdown learnt at a peak of
            # load would refuse every later solve
            self.slowdown = max(1.0, self.slowdown * (1.0 - SLOWDOWN_RATE))
            return False
        solver.set_outer_cap(outer, inner_cap)
        self._pending = (solver, fixed, c.iteration * size)
        return True

    def _settle(self) -> None:
        """Charge the last admitted solve what it did (its iterations)."""
        if self._pending is None:
            return
        solver, fixed, per_iteration = self._pending
        self._pending = None
        predicted = fixed + per_iteration * solver.last_iterations
        self._spent += predicted
        if self.wall_clock:
            ratio = solver.last_solve_cpu / predicted
            ratio = min(max(ratio, SLOWDOWN_RANGE[0]), SLOWDOWN_RANGE[1])
            self.slowdown += SLOWDOWN_RATE * (ratio - self.slowdown)
