"""Benchmark of the relaxed QP's cost: ``python tests/bench/bench_relaxation.py``.

The kinematic loop of ``bench_controller_step`` (JVRC-1, the paper's constraint set, adaptive
gains) runs feasible for a while, then an incompatible pair of rows is switched on (the right
elbow's lower bound 0.3 rad above its position and its upper bound 0.3 rad below: a "meeting
rows" set) and the loop goes on relaxed. Prints the step and solve medians / p99 of the hard
cycles and of the relaxed ones, their ratio, the iterations, and the relaxation reported.
"""

import argparse
import time

import numpy as np
import pinocchio as pin
from bench_controller_step import config, standing_state

from controller_pkg.config import build_controller
from controller_pkg.qp.relaxing_solver import RELAXED


def run(steps: int) -> dict:
    robot, cfg = config(True, "adaptive_gains")
    cfg["constraints"]["elbow_window"] = {
        "type": "joint_position", "joints": ["R_ELBOW_P"],
        "formulation": {"type": "adaptive_gains", "h_d": 0.1}}
    ctl = build_controller(cfg, robot)
    model = robot.model
    q, v = standing_state(robot, ctl)
    window = next(p.geometry for p in ctl.builder.constraints if p.name == "elbow_window")
    elbow = 7 + robot.joint_index("R_ELBOW_P")
    dt = ctl.dt
    out = {"hard": [], "relaxed": []}
    iters = {"hard": [], "relaxed": []}
    relaxation, failures = [], 0
    for k in range(steps):
        if k == steps // 2:  # the window shuts: lower above upper
            window.bound.set(q[elbow] + 0.3, 0.0, k * dt, 0)
            window.bound.set(q[elbow] - 0.3, 0.0, k * dt, 1)
        try:
            res = ctl.step(k * dt, q[7:], (q[3:7], v[3:6]))
        except Exception:  # noqa: BLE001 - counted and reported
            failures += 1
            continue
        kind = "relaxed" if res.qp_status == RELAXED else "hard"
        if k > 10:
            t = res.times
            out[kind].append((t.total * 1e3, t.solve * 1e3, t.estimate * 1e3,
                              t.kinematics * 1e3, t.assembly * 1e3))
            iters[kind].append(res.qp_iterations)
        if kind == "relaxed":
            relaxation.append(max(float(np.max(c.relaxation)) for c in res.constraints))
        vdot = res.vdot
        q = pin.integrate(model, q, v * dt + 0.5 * vdot * dt * dt)
        v = v + vdot * dt
    return {"times": {k: np.asarray(v) for k, v in out.items()}, "iterations": iters,
            "relaxation": relaxation, "failures": failures,
            "stats": (ctl.solver.relaxed_cycles, ctl.solver.hard_failures,
                      ctl.solver.relaxation.task_stage_failures)}


def main() -> None:
    """Run and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=1000)
    args = parser.parse_args()
    t0 = time.perf_counter()
    out = run(args.steps)
    relaxed, hard_failures, task_failures = out["stats"]
    print(f"JVRC-1, {args.steps} steps (the window shuts at step {args.steps // 2}): "
          f"{relaxed} cycles relaxed, {hard_failures} hard QPs failed, {task_failures} task "
          f"stages failed, {out['failures']} cycles failed; wall {time.perf_counter() - t0:.1f} s")
    print(f"{'cycles':<10}{'n':>6}{'step med':>10}{'step p99':>10}{'solve med':>10}"
          f"{'solve p99':>10}{'iter med':>10}")
    med = {}
    for kind in ("hard", "relaxed"):
        t = out["times"][kind]
        if not len(t):
            print(f"{kind:<10}{0:>6}")
            continue
        med[kind] = np.median(t[:, 1])
        step, solve = t[:, 0], t[:, 1]
        print(f"{kind:<10}{len(t):>6}{np.median(step):>10.3f}{np.percentile(step, 99):>10.3f}"
              f"{np.median(solve):>10.3f}{np.percentile(solve, 99):>10.3f}"
              f"{np.median(out['iterations'][kind]):>10.0f}   (estimate, kinematics, "
              f"assembly medians {', '.join(f'{np.median(t[:, i]):.3f}' for i in (2, 3, 4))})")
    if len(med) == 2:
        print(f"relaxed / hard solve median: {med['relaxed'] / med['hard']:.1f}x")
    if out["relaxation"]:
        print(f"largest relaxation per relaxed cycle: median {np.median(out['relaxation']):.3g}, "
              f"max {np.max(out['relaxation']):.3g} (rad/s^2)")


if __name__ == "__main__":
    main()
