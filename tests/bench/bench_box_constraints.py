"""The joint-bound rows three ways, on the QPs of a closed loop: ``python
tests/bench/bench_box_constraints.py [--scenario scenarios/iva_collision.yaml] [--rounds 3]``.

The scenario is played in lockstep in this process (``campaign.lockstep_run``: the simulator
and the controller library), its controller's solver wrapped to keep a copy of every QP. The
kept sequence is then solved again by ProxQP alone (dense, PrimalDualLDLT, the controller's
tolerance, caps and warm start: ``update`` + ``solve`` from the previous result), once per
form, the forms interleaved problem by problem (each problem's order rotated) and the whole
sequence ``--rounds`` times:

- ``rows``: the row form (``QpProblem.row_form``), a one-sided row per joint bound (the
  default joint limits: a lower and an upper row per joint, u = +1e20);
- ``two-sided``: the builder's folded QP (``qp/column_fold.py``), one row l <= vdot_j <= u
  per joint, the max of the lowers and the min of the uppers;
- ``box``: the folded rows given to ProxQP as its box constraints (``box_constraints=True``,
  ``l_box``/``u_box`` over all of x, +-1e20 off the joints);
- ``no joint rows``: the QP without them (a different problem: the floor of what the joint
  bounds cost, not a candidate).

Prints per form: solve time median and p99 [ms], the paired ratio to ``rows`` (median over the
problems of time / rows' time), each round's ratio of medians (their spread is the noise),
iterations (median, p99, max), unsolved QPs and the largest difference of the solution from
the row form's (vdot, and all of x: the forces' internal part is set only by the 1e-6
regularisation). The 1-min load is printed beside them.

Then the whole controller step: the run's sensor inputs (and its timeline events, at their
cycles) replayed into two controllers built from the scenario, one folding the joint bounds
(the default) and one not (``QpBuilder(fold_columns=False)``: the row form, the code path
before the fold), stepped alternately cycle by cycle, ``--rounds`` times: step median and p99
[ms], the paired ratio folded / rows, each round's ratio of medians, and the largest difference
of their commands q* (open loop: both see the same states).
"""

import argparse
import os
import time
from functools import partial

import numpy as np

from controller_pkg import config as controller_config
from controller_pkg.analysis.run import robot_for
from controller_pkg.campaign import lockstep_run
from controller_pkg.errors import ControllerError
from controller_pkg.qp.proxsuite_build import proxsuite  # the build QP_REPRODUCIBLE asks for
from controller_pkg.qp.qp_builder import FOLDED_BLOCK, QP_INFINITY, QpBuilder
from controller_pkg.scenario import load_scenario

FORMS = ("rows", "two-sided", "box", "no joint rows")
#: problems left out at the start (the solvers' initialisation)
SKIP = 10
_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED


class KeepingSolver:
    """Wraps a controller's solver: keeps a copy of every problem it is given."""

    def __init__(self, inner):
        self.inner, self.problems = inner, []

    def solve(self, problem):
        """Keep the problem, then solve it with the wrapped solver."""
        self.problems.append(problem.copy())
        return self.inner.solve(problem)

    def __getattr__(self, name):
        return getattr(self.inner, name)


def record(path: str):
    """(the problems, the controller's inputs (t, joints, imu) per cycle, the run) of a
    lockstep run of the scenario at ``path``."""
    build, kept, inputs = lockstep_run.build_controller, [], []

    def keeping(*args, **kwargs):
        ctl = build(*args, **kwargs)
        ctl.solver = KeepingSolver(ctl.solver)
        kept.append(ctl.solver)
        step = ctl.step

        def recorded_step(t, joints, imu):
            inputs.append((t, np.array(joints), tuple(np.array(a) for a in imu)))
            return step(t, joints, imu)

        ctl.step = recorded_step
        return ctl

    lockstep_run.build_controller = keeping
    try:
        run = lockstep_run.run_lockstep(load_scenario(path))
    finally:
        lockstep_run.build_controller = build
    return kept[0].problems, inputs, run


def replay_controller(scenario, fold: bool):
    """(controller, its timeline as [(t from the first cycle [s], action)]) of the scenario."""
    build = controller_config.QpBuilder
    controller_config.QpBuilder = partial(QpBuilder, fold_columns=fold)
    try:
        ctl = controller_config.build_controller(scenario.controller, robot_for(scenario))
    finally:
        controller_config.QpBuilder = build
    tasks = {t.name: t for t in ctl.builder.tasks}
    constraints = {p.name: p for p in ctl.builder.constraints}
    events = [(e.t, lockstep_run._apply_event(e, tasks, constraints))
              for e in sorted(scenario.timeline, key=lambda e: e.t)]
    return ctl, events


def replay_steps(scenario, inputs, rounds: int) -> dict:
    """Step times [s] (rounds, cycles) and commands q* per variant ("folded", "rows")."""
    out = {v: {"time": [], "q": []} for v in ("folded", "rows")}
    t_first = inputs[0][0]
    for r in range(rounds):
        runs = {v: replay_controller(scenario, v == "folded") for v in out}
        times = {v: [] for v in out}
        for k, (t, joints, imu) in enumerate(inputs):
            order = ("folded", "rows") if (k + r) % 2 == 0 else ("rows", "folded")
            for v in order:
                ctl, events = runs[v]
                while events and round((t - t_first) * 1e9) >= round(events[0][0] * 1e9):
                    due, apply = events.pop(0)
                    apply(t_first + due)
                t0 = time.perf_counter()
                try:
                    q = ctl.step(t, joints, imu).command.q
                except ControllerError:
                    q = np.full(len(joints), np.nan)
                    ctl.hold()
                times[v].append(time.perf_counter() - t0)
                if r == 0:
                    out[v]["q"].append(q.copy())
        for v in out:
            out[v]["time"].append(times[v])
    return {v: {"time": np.asarray(o["time"]), "q": np.asarray(o["q"])} for v, o in out.items()}


def forms(p) -> dict:
    """The arguments of ProxQP's ``init``/``update`` for each form of the folded problem p."""
    fs = p.layout.rows(FOLDED_BLOCK)
    r = p.row_form()
    head = (p.H, p.g, p.A, p.b)
    rest = (p.C[:fs.start], p.l[:fs.start], p.u[:fs.start])
    lo, hi = np.full(p.H.shape[0], -QP_INFINITY), np.full(p.H.shape[0], QP_INFINITY)
    columns = np.asarray(p.layout.fold.columns)
    lo[columns], hi[columns] = p.l[fs], p.u[fs]
    return {"rows": ((*head, r.C, r.l, r.u), {}),
            "two-sided": ((*head, p.C, p.l, p.u), {}),
            "box": ((*head, *rest), {"l_box": lo, "u_box": hi}),
            "no joint rows": ((*head, *rest), {})}


class FormSolver:
    """One persistent dense ProxQP for one form, set as the controller's ProxQpSolver."""

    def __init__(self, box: bool, max_iter: int, max_iter_in: int, eps_abs: float):
        self.box, self.settings = box, (max_iter, max_iter_in, eps_abs)
        self.qp = None

    def solve(self, args, kwargs) -> tuple[float, int, np.ndarray, bool]:
        """(time [s], iterations, x, solved)."""
        guess = proxsuite.proxqp.InitialGuess
        t0 = time.perf_counter()
        if self.qp is None:
            H, A, C = args[0], args[2], args[4]
            qp = proxsuite.proxqp.dense.QP(
                H.shape[0], A.shape[0], C.shape[0], box_constraints=self.box,
                dense_backend=proxsuite.proxqp.dense.DenseBackend.PrimalDualLDLT)
            s = qp.settings
            s.max_iter, s.max_iter_in, s.eps_abs = self.settings
            s.eps_rel, s.verbose = 0.0, False
            s.initial_guess = guess.EQUALITY_CONSTRAINED_INITIAL_GUESS
            qp.init(*args, **kwargs)
            qp.solve()
            s.initial_guess = guess.COLD_START_WITH_PREVIOUS_RESULT
            self.qp = qp
        else:
            self.qp.update(*args, **kwargs)
            self.qp.solve()
        elapsed = time.perf_counter() - t0
        res = self.qp.results
        return elapsed, int(res.info.iter), res.x.copy(), res.info.status == _SOLVED


def main() -> None:
    """Record, solve each form, print."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="scenarios/iva_collision.yaml")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    problems, inputs, run = record(args.scenario)
    p0 = problems[0]
    fold = p0.layout.fold
    if fold is None:
        raise SystemExit("no joint-bound rows in this scenario's QPs: nothing to compare")
    print(f"{args.scenario}: {len(problems)} QPs (lockstep run, {run.qp_failures} failures, "
          f"{run.relaxed_cycles} relaxed); x of size {p0.H.shape[0]}, {p0.A.shape[0]} "
          f"equalities; row form {p0.row_form().C.shape[0]} inequality rows, of which "
          f"{len(fold.rows)} select a joint ({len(fold.columns)} joints); proxsuite build "
          f"{proxsuite._submodule.__name__.rsplit('.', 1)[-1]}; load {os.getloadavg()[0]:.2f}")
    built = [forms(p) for p in problems]
    enforced = [int(np.sum(b["two-sided"][0][5][p.layout.rows(FOLDED_BLOCK)] > -QP_INFINITY)
                    + np.sum(b["two-sided"][0][6][p.layout.rows(FOLDED_BLOCK)] < QP_INFINITY))
                for p, b in zip(problems, built, strict=True)]
    print(f"joint bounds enforced (finite) per QP: median {np.median(enforced):.0f}, max "
          f"{max(enforced)}")
    caps = (20, 10, 1e-6)  # ProxQpSolver's defaults: max_iter, max_iter_in, eps_abs
    solvers = {f: FormSolver(f == "box", *caps) for f in FORMS}
    out = {f: {"time": [], "it": [], "x": [], "ok": []} for f in FORMS}
    n = len(problems)
    for k in range(n * args.rounds):
        b = built[k % n]
        order = FORMS[k % len(FORMS):] + FORMS[:k % len(FORMS)]
        for f in order:
            dt, it, x, ok = solvers[f].solve(*b[f])
            o = out[f]
            o["time"].append(dt)
            o["it"].append(it)
            o["x"].append(x)
            o["ok"].append(ok)
    nv = p0.layout.nv
    ref_t = np.asarray(out["rows"]["time"]).reshape(args.rounds, n)[:, SKIP:]
    ref_x = np.asarray(out["rows"]["x"])
    print(f"{'form':<15}{'med ms':>8}{'p99 ms':>8}{'paired':>8}  {'per-round ratios':<22}"
          f"{'it med':>7}{'p99':>5}{'max':>5}{'unsolved':>9}{'max|dvdot|':>12}{'max|dx|':>10}")
    for f in FORMS:
        o = out[f]
        t = np.asarray(o["time"]).reshape(args.rounds, n)[:, SKIP:]
        it = np.asarray(o["it"]).reshape(args.rounds, n)[:, SKIP:]
        x = np.asarray(o["x"])
        rounds = np.median(t, axis=1) / np.median(ref_t, axis=1)
        print(f"{f:<15}{np.median(t) * 1e3:>8.3f}{np.percentile(t, 99) * 1e3:>8.3f}"
              f"{np.median(t / ref_t):>8.3f}  {' '.join(f'{r:.3f}' for r in rounds):<22}"
              f"{np.median(it):>7.0f}{np.percentile(it, 99):>5.0f}{it.max():>5}"
              f"{o['ok'].count(False):>9}"
              f"{np.max(np.abs(x[:, :nv] - ref_x[:, :nv])):>12.1e}"
              f"{np.max(np.abs(x - ref_x)):>10.1e}")
    print(f"load {os.getloadavg()[0]:.2f} (1-min average; 2 cores shared)")
    steps = replay_steps(run.scenario, inputs, args.rounds)
    ref = steps["rows"]["time"][:, SKIP:]
    print(f"controller step, the run's {len(inputs)} inputs replayed, alternately, "
          f"{args.rounds} rounds")
    print(f"{'variant':<15}{'med ms':>8}{'p99 ms':>8}{'paired':>8}  per-round ratios")
    for v in ("rows", "folded"):
        t = steps[v]["time"][:, SKIP:]
        rounds = np.median(t, axis=1) / np.median(ref, axis=1)
        print(f"{v:<15}{np.median(t) * 1e3:>8.3f}{np.percentile(t, 99) * 1e3:>8.3f}"
              f"{np.median(t / ref):>8.3f}  {' '.join(f'{x:.3f}' for x in rounds)}")
    dq = np.abs(steps["folded"]["q"] - steps["rows"]["q"])
    print(f"max |q*_folded - q*_rows| {np.nanmax(dq):.1e} rad (open loop, same states); "
          f"failed steps {int(np.isnan(dq).any(axis=1).sum())}; load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
