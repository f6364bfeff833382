"""The QP solve budget: deterministic caps from the cost model, one budget per cycle, the wall
clock in real time only, and a spent budget held and counted."""

import math
import time

import numpy as np
import pytest
from test_controller import DT, config, imu, standing_q
from test_relaxation import KNEES

from controller_pkg.config import build_controller
from controller_pkg.errors import ConfigurationError, InfeasibleQp
from controller_pkg.qp import proxqp_solver
from controller_pkg.qp.proxqp_solver import ProxQpSolver
from controller_pkg.qp.solve_budget import SolveBudget, SolveCosts
from controller_pkg.robot_model import RobotModel

COSTS = SolveCosts(init=1e-6, setup=1e-7, iteration=1e-8)


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


class FakeSolver:
    """What the budget reads of a solver; ``run`` stands for a solve of ``iterations``."""

    max_iter_in = 9

    def __init__(self, cold=False):
        self.cold, self.cap, self.cap_in = cold, None, None
        self.last_iterations, self.last_solve_time, self.last_solve_cpu = 0, 0.0, 0.0

    def will_initialise(self, shape):
        return self.cold

    def set_outer_cap(self, cap, cap_in=None):
        self.cap, self.cap_in = cap, cap_in

    def run(self, iterations, seconds=0.0, cpu=None):
        self.last_iterations, self.last_solve_time = iterations, seconds
        self.last_solve_cpu = seconds if cpu is None else cpu
        self.cold = False


def test_the_cap_is_what_the_cost_model_leaves_for_the_solve():
    budget = SolveBudget(0.01, wall_clock=False, costs=COSTS)
    budget.start()
    s, shape = FakeSolver(cold=True), (10, 5, 15)  # 200 elements
    assert budget.admit(s, shape, share=0.5)
    # (0.005 - init 2e-4) / (iteration 2e-6 x 4 inner per outer)
    assert s.cap == math.floor((0.005 - 1e-6 * 200) / (1e-8 * 200 * 4))
    s.run(30)
    assert budget.spent == pytest.approx(1e-6 * 200 + 30 * 1e-8 * 200)
    left = (0.01 - budget.spent) / 2  # warm: set-up only; half of what is left
    t = FakeSolver()
    assert budget.admit(t, shape, remaining=2)
    assert t.cap == math.floor((left - 1e-7 * 200) / (1e-8 * 200 * 4))
    assert s.cap_in is None and t.cap_in is None  # the solver's own inner cap


def test_a_strict_solve_has_its_inner_iterations_capped_at_the_prediction():
    """A speculative solve (strict) cannot overrun its part: each outer iteration is predicted
    at the inner cap it is given, the prediction's 4 (+ 1), not the solver's 9 (+ 1), so it gets
    twice the outer iterations it had at the solver's own cap."""
    budget = SolveBudget(0.01, wall_clock=False, costs=COSTS)
    budget.start()
    s, shape = FakeSolver(), (10, 5, 15)
    assert budget.admit(s, shape, share=0.5, strict=True)
    assert s.cap_in == 4
    assert s.cap == math.floor((0.005 - 1e-7 * 200) / (1e-8 * 200 * 5))
    # its whole cap at its inner cap stays within its part
    s.run(s.cap * (s.cap_in + 1))
    assert budget.spent <= 0.005


@pytest.mark.parametrize("inner", ["predicted", "worst"])
def test_a_cycle_whose_solves_use_their_whole_caps_stays_within_its_budget(inner):
    rng = np.random.default_rng(0)
    costs = SolveCosts()
    worst = (FakeSolver.max_iter_in + 1) / costs.inner_per_outer  # the overrun a cap allows
    for _ in range(200):  # random cascades: 1 to 6 solves of random shapes, cold or warm
        seconds = float(rng.uniform(1e-3, 5e-3))
        budget = SolveBudget(seconds, wall_clock=False, costs=costs)
        budget.start()
        count = int(rng.integers(1, 7))
        for k in range(count):
            s = FakeSolver(cold=bool(rng.integers(2)))
            shape = tuple(int(x) for x in rng.integers(10, 200, size=3))
            if not budget.admit(s, shape, share=0.5 if k == 0 else 1.0,
                                remaining=count - k):
                break
            per_outer = costs.inner_per_outer if inner == "predicted" else s.max_iter_in + 1
            s.run(int(s.cap * per_outer))  # every outer iteration it may run
        assert budget.spent <= seconds * (1 + 1e-9 if inner == "predicted" else worst)


def test_no_time_left_is_counted_and_the_solve_not_started():
    budget = SolveBudget(1e-4, wall_clock=False, costs=COSTS)
    budget.start()
    s = FakeSolver(cold=True)
    assert not budget.admit(s, (100, 20, 80), 1.0)  # init alone is 1e-2 s
    assert budget.exhausted == 1 and s.cap is None


def test_the_wall_clock_learns_the_slowdown_in_real_time_only():
    for wall in (False, True):
        budget = SolveBudget(0.004, wall_clock=wall, costs=COSTS)
        shape = (10, 5, 15)
        caps = []
        for _ in range(10):  # each solve takes 10x its predicted time (a loaded machine)
            budget.start()
            s = FakeSolver()
            assert budget.admit(s, shape)
            caps.append(s.cap)
            s.run(5, seconds=10 * (1e-7 * 200 + 5 * 1e-8 * 200))
        assert (caps[-1] < caps[0] / 5) is wall
        assert budget.slowdown == (pytest.approx(10.0, rel=0.2) if wall else 1.0)


def test_a_preempted_solve_does_not_shrink_the_next_caps():
    """The slowdown is the solves' CPU time against the prediction: a solve that waited 10x
    its work for a core (wall) while working at the predicted speed (CPU) teaches nothing."""
    budget = SolveBudget(0.004, wall_clock=True, costs=COSTS)
    shape, caps = (10, 5, 15), []
    predicted = 1e-7 * 200 + 5 * 1e-8 * 200
    for _ in range(10):
        budget.start()
        s = FakeSolver()
        assert budget.admit(s, shape)
        caps.append(s.cap)
        s.run(5, seconds=10 * predicted, cpu=predicted)
    # (the wall clock also counts the microseconds since start(): a cap may differ by one)
    assert min(caps) >= max(caps) - 1 and budget.slowdown == pytest.approx(1.0)


def test_the_wall_clock_refuses_a_solve_once_the_cycle_has_spent_it():
    budget = SolveBudget(0.002, wall_clock=True, costs=COSTS)
    budget.start()
    time.sleep(0.003)
    assert not budget.admit(FakeSolver(), (10, 5, 15))
    deterministic = SolveBudget(0.002, wall_clock=False, costs=COSTS)
    deterministic.start()
    time.sleep(0.003)
    assert deterministic.admit(FakeSolver(), (10, 5, 15))


def _run(ctl, steps):
    """(status, command q or None when held) of ``steps`` cycles."""
    q, v = standing_q(ctl.robot), np.zeros(ctl.robot.nv)
    out = []
    for k in range(steps):
        try:
            r = ctl.step(k * DT, q[7:], imu(q, v))
            out.append((r.qp_status, r.command.q.copy()))
        except InfeasibleQp as exc:
            out.append((exc.status, None))
    return out


def test_lockstep_commands_do_not_depend_on_the_machine_load(robot, monkeypatch):
    runs = []
    for slow in (0.0, 0.004):
        original = proxqp_solver.ProxQpSolver.solve_arrays

        def slowed(self, *args, slow=slow, original=original):
            time.sleep(slow)
            return original(self, *args)

        monkeypatch.setattr(proxqp_solver.ProxQpSolver, "solve_arrays", slowed)
        ctl = build_controller(config(constraints=KNEES), robot)  # realtime False: lockstep
        runs.append(_run(ctl, 6))
        monkeypatch.undo()
    assert [s for s, _ in runs[0]] == [s for s, _ in runs[1]]
    for (_, a), (_, b) in zip(*runs, strict=True):
        np.testing.assert_array_equal(a, b)
    assert ctl.solver.budget.wall_clock is False


def test_in_real_time_a_slow_solver_runs_out_of_budget_and_the_cycle_holds(robot,
                                                                            monkeypatch):
    original = proxqp_solver.ProxQpSolver.solve_arrays

    def slowed(self, *args):
        time.sleep(0.003)  # each solve: more than half of the 4 ms budget
        return original(self, *args)

    monkeypatch.setattr(proxqp_solver.ProxQpSolver, "solve_arrays", slowed)
    ctl = build_controller(config(constraints=KNEES), robot, realtime=True)
    statuses = [s for s, _ in _run(ctl, 6)]
    assert ctl.solver.budget.wall_clock and ctl.solver.budget_exhausted >= 1
    assert any("time budget exhausted" in s for s in statuses), statuses


def test_the_budget_is_on_by_default_and_configurable(robot):
    ctl = build_controller(config(), robot)
    budget = ctl.solver.budget
    assert budget.seconds == pytest.approx(0.8 * DT) and not budget.wall_clock
    assert build_controller(config(), robot, realtime=True).solver.budget.wall_clock
    on = build_controller(config(qp={"wall_clock": "on", "time_budget": 0.5}), robot)
    assert on.solver.budget.wall_clock and on.solver.budget.seconds == pytest.approx(0.5 * DT)
    off = build_controller(config(qp={"wall_clock": "off"}), robot, realtime=True)
    assert not off.solver.budget.wall_clock
    assert build_controller(config(qp={"time_budget": 0.0}), robot).solver.budget is None
    for bad, name in (({"time_budget": 1.5}, "qp.time_budget"),
                      ({"wall_clock": "sometimes"}, "qp.wall_clock")):
        with pytest.raises(ConfigurationError, match=name):
            build_controller(config(qp=bad), robot)


def test_a_solve_stopped_by_its_cap_keeps_its_iterate(robot):
    ctl = build_controller(config(constraints=KNEES, qp={"time_budget": 0.0}), robot)
    q, v = standing_q(robot), np.zeros(robot.nv)
    ctl.solver.relaxation = None  # the hard QP alone
    solver = ctl.solver.hard
    solver.set_outer_cap(1)
    with pytest.raises(InfeasibleQp, match="MAX_ITER"):
        ctl.step(0.0, q[7:], imu(q, v))
    assert solver.initialisations == 1 and solver.last_iterations > 0
    with pytest.raises(InfeasibleQp, match="MAX_ITER"):
        ctl.step(DT, q[7:], imu(q, v))
    assert solver.initialisations == 1  # continued from its iterate, not initialised again
    assert isinstance(solver, ProxQpSolver)


def test_a_refused_solve_lets_the_learnt_slowdown_decay():
    budget = SolveBudget(0.004, wall_clock=True, costs=COSTS)
    budget.slowdown = 20.0  # learnt at a peak of load
    shape = (100, 20, 80)  # 10 000 elements: set-up 1 ms, an outer iteration 1 ms
    refused = 0
    for _ in range(30):
        budget.start()
        s = FakeSolver()
        if budget.admit(s, shape):
            break
        refused += 1
    assert 0 < refused < 30 and budget.exhausted == refused


def test_a_solve_that_overran_its_share_takes_the_overrun_from_its_own_part():
    budget = SolveBudget(0.004, wall_clock=False, costs=COSTS)
    budget.start()
    hard = FakeSolver()
    assert budget.admit(hard, (10, 5, 15), share=0.4)
    hard.run(hard.cap * 10)  # every outer iteration to its inner cap: over its prediction
    assert budget.spent > 0.4 * 0.004
    budget.close_share(0.4)
    assert budget.spent == pytest.approx(0.4 * 0.004)  # the relaxation keeps its 60 %
