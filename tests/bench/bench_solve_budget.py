"""Benchmark of the QP solve budget: ``python tests/bench/bench_solve_budget.py``.

The worst cycles come from QPs that cannot all hold: the fault suite's solver cases (a joint
bound's lower and upper rows crossed, a CoM polygon at the toes, a hand target 1.2 m away)
and the campaign's ``incompatible`` class (shoulder windows ramped shut against an elbow
distance). Each is played in lockstep in this process (``campaign.lockstep_run``: the
simulator and the controller library, no DDS), with the iteration caps alone (``before``:
``qp.time_budget: 0``, last session's default), with the default budget (``after``: 0.8 dt,
the deterministic cost model: what a lockstep run does) and with the wall clock on too
(``after, wall clock``: what the node does in real time), interleaved run by run so the
machine's load falls on all alike. Prints, per case and over all: the solve time of every
cycle (the hard attempt and the relaxation, failed ones included) at p50, p99 and p100, in ms
and as a share of dt, the cycles held, and the ratio after/before of p100; then the cost
model's constants against
what the solves of the run cost (least squares), and the load.
"""

import argparse
import gc
import os
import time

import numpy as np

from controller_pkg.campaign.generate import HALF_SITTING, generate
from controller_pkg.campaign.lockstep_run import run_lockstep
from controller_pkg.qp import proxqp_solver, relaxing_solver
from controller_pkg.qp.solve_budget import SolveCosts
from controller_pkg.scenario import parse_scenario

DT = 0.005
TASKS = {"posture": {"type": "posture", "kp": 10.0},
         "com": {"type": "com", "kp": 10.0, "weight": 100.0},
         "right_hand": {"type": "frame_position", "frame": "r_wrist", "kp": 50.0,
                        "weight": 100.0, "max_error": 0.05}}


def _fault_case(name: str, constraints: dict, timeline: list, duration: float) -> dict:
    return {"name": name, "description": name, "duration": duration,
            "formulation": "adaptive_gains",
            "sim": {"initial_posture": {"joints": list(HALF_SITTING),
                                        "positions": list(HALF_SITTING.values())}},
            "controller": {"tasks": TASKS, "constraints": constraints},
            "timeline": timeline, "analysis": {"constraints": list(constraints)}}


def cases(n_incompatible: int, duration: float) -> dict[str, dict]:
    """Scenario dicts by case name."""
    elbow = HALF_SITTING["R_ELBOW_P"]
    window = {"elbow": {"type": "joint_position", "joints": ["R_ELBOW_P"],
                        "formulation": {"type": "adaptive_gains", "h_d": 0.1}}}
    out = {
        "meeting rows": _fault_case("meeting_rows", window, [
            {"t": 0.2, "bound": "elbow", "row": 0, "value": elbow + 0.3},
            {"t": 0.2, "bound": "elbow", "row": 1, "value": elbow - 0.3}], duration),
        # (a polygon sharing no point with the feet is now refused: this one overlaps their
        # front edge by about 2 cm, well ahead of the CoM)
        "CoM polygon at the toes": _fault_case("com_polygon_toes", {"toes": {
            "type": "com_polygon",
            "vertices": [[0.10, -0.1], [0.25, -0.1], [0.25, 0.1], [0.10, 0.1]],
            "formulation": {"type": "adaptive_gains", "h_d": 0.03}}}, [], duration),
        "hand 1.2 m away": _fault_case("hand_far", {}, [
            {"t": 0.1, "target": "right_hand", "point": [1.2, -0.2, 0.8]}], duration),
    }
    for g in generate(n_incompatible, 0, max(duration, 1.0), classes=("incompatible",)):
        out[f"incompatible {g.name}"] = g.raw
    return out


class SolveTimes:
    """Wall and CPU time of every RelaxingSolver.solve (failed ones too), every ProxQP solve.

    The CPU time is this thread's (``time.thread_time``): what the solves cost, without the
    time the process waited for a core; a wall figure far above it is preemption, not the
    solver.
    """

    def __init__(self):
        self.cycles, self.cpu, self.solves, self.work = [], [], [], []
        solve = relaxing_solver.RelaxingSolver.solve
        arrays = proxqp_solver.ProxQpSolver.solve_arrays
        times = self

        def timed_solve(self, problem):
            t0, c0, first = time.perf_counter(), time.thread_time(), len(times.solves)
            try:
                return solve(self, problem)
            finally:
                times.cycles.append(time.perf_counter() - t0)
                times.cpu.append(time.thread_time() - c0)
                times.work.append(predicted(times.solves[first:]))

        def timed_arrays(self, H, g, A, b, C, l, u):
            cold = self.will_initialise((H.shape[0], A.shape[0], C.shape[0]))
            out = arrays(self, H, g, A, b, C, l, u)
            times.solves.append(((A.shape[0] + C.shape[0]) * H.shape[0], cold,
                                 self.last_iterations, self.last_solve_time))
            return out

        relaxing_solver.RelaxingSolver.solve = timed_solve
        proxqp_solver.ProxQpSolver.solve_arrays = timed_arrays

    def take(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(wall time, CPU time, predicted cost) of each cycle's solves since the last take [s]."""
        out = np.asarray(self.cycles), np.asarray(self.cpu), np.asarray(self.work)
        self.cycles, self.cpu, self.work = [], [], []
        return out


MODEL = SolveCosts()


def predicted(solves, c: SolveCosts = MODEL) -> float:
    """The cost model's figure for a cycle's solves (its work, whatever the load) [s]."""
    return sum((c.init if cold else c.setup) * size + c.iteration * size * it
               for size, cold, it, _ in solves)


def measured_costs(solves) -> SolveCosts:
    """Medians per element of (init, setup, inner iteration) over the recorded solves.

    init: cold solves (minus their iterations at the model's rate); setup: warm solves of at
    most one iteration; iteration: warm solves of 10 or more, less the measured set-up.
    """
    s = np.array(solves, dtype=float)
    size, cold, it, t = s.T
    warm = cold == 0
    setup = np.median(t[warm & (it <= 1)] / size[warm & (it <= 1)])
    long = warm & (it >= 10)
    iteration = np.median((t[long] / size[long] - setup) / it[long]) if long.any() else np.nan
    init = np.median(t[cold == 1] / size[cold == 1] - iteration * it[cold == 1])
    return SolveCosts(float(init), float(setup), float(iteration))


def row(name: str, t: np.ndarray, c: np.ndarray, held: int) -> str:
    ms = 1e3 * np.percentile(t, [50, 99, 100])
    return (f"{name:<44}{len(t):>7}{ms[0]:>8.2f}{ms[1]:>8.2f}{ms[2]:>9.2f}"
            f"{100 * ms[2] / (1e3 * DT):>9.0f}%{1e3 * c.max():>10.2f}{held:>6}")


def main() -> None:
    """Run the cases, print the table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--incompatible", type=int, default=3,
                        help="scenarios of the incompatible class")
    parser.add_argument("--duration", type=float, default=2.0, help="each run's [s]")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    times = SolveTimes()
    runs = cases(args.incompatible, args.duration)
    # no cyclic garbage collection inside the runs (collected between them): a full collection
    # of this process's objects (82 ms of CPU) or a second-generation one (1.5-3 ms) landed
    # inside a timed cycle now and then and was read as the solver's (cycles of 11.8 and
    # 52.9 ms of "solver" CPU); the nodes freeze their start-up objects and collect rarely
    gc.collect()
    gc.freeze()
    gc.disable()
    variants = {"before": {"time_budget": 0.0}, "after": {},
                "after, wall clock": {"wall_clock": "on"}}
    per = {(c, v): [] for c in runs for v in variants}
    work = {k: [] for k in per}
    cpu = {k: [] for k in per}
    held = dict.fromkeys(per, 0)
    t0 = time.perf_counter()
    for _ in range(args.repeats):
        for case, raw in runs.items():
            for variant, qp in variants.items():  # interleaved: the same load on both
                scenario = parse_scenario({**raw, "controller": {
                    **raw["controller"], "qp": {**raw["controller"].get("qp", {}), **qp}}})
                run = run_lockstep(scenario)
                gc.collect()
                wall, used, model = times.take()
                per[case, variant].append(wall)
                cpu[case, variant].append(used)
                work[case, variant].append(model)
                held[case, variant] += run.qp_failures
    print(f"JVRC-1, lockstep, dt {DT * 1e3:g} ms, {args.duration:g} s a run, {args.repeats} "
          f"repeat(s); wall {time.perf_counter() - t0:.0f} s; load "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(f"{'solve time per cycle [ms]':<44}{'cycles':>7}{'p50':>8}{'p99':>8}{'p100':>9}"
          f"{'p100/dt':>10}{'CPU p100':>10}{'held':>6}")
    def every(series, variant, skip=0):  # one variant's cycles over all cases and runs
        return np.concatenate([t[skip:] for c in runs for t in series[c, variant]])

    worst = {}
    for variant in variants:
        for case in runs:
            t, c = np.concatenate(per[case, variant]), np.concatenate(cpu[case, variant])
            print(row(f"{variant}: {case}", t, c, held[case, variant]))
        worst[variant] = every(per, variant).max()
        # where the worst cycles fall: the first ones of a run (cold solvers) or later
        print(row(f"{variant}: all, past each run's first 10 cycles", every(per, variant, 10),
                  every(cpu, variant, 10), 0))
        print(row(f"{variant}: all", every(per, variant), every(cpu, variant),
                  sum(held[c, variant] for c in runs)))
    for variant in list(variants)[1:]:
        print(f"p100 {variant} / before: {worst[variant] / worst['before']:.3f}")
    for title, series in (
            ("the solver's work per cycle, by the cost model (load-independent)", work),
            ("the solves' CPU time per cycle (this thread's; wall minus this is waiting for a "
             "core)", cpu)):
        print(f"{title} [ms]: p99 / p100 (p100 / dt)")
        for variant in variants:
            w = 1e3 * every(series, variant)
            print(f"  {variant:<20} {np.percentile(w, 99):6.2f} / {w.max():6.2f} "
                  f"({100 * w.max() / (1e3 * DT):.0f}%)")
    fit, model = measured_costs(times.solves), SolveCosts()
    print("cost model per element of (n_eq + n_in) x n [ns]: "
          + ", ".join(f"{k} {1e9 * getattr(model, k):.1f} (median on this run "
                      f"{1e9 * getattr(fit, k):.1f})" for k in ("init", "setup", "iteration")))


if __name__ == "__main__":
    main()
