"""Side study: ProxQP's initial guess and dense backend on the problems of the costly cases.

    python tests/bench/proxqp_initial_guess.py [--steps 1000] [--cases relative_velocity/...]

Each case of ``bench_constraint_types`` named here is run once in its closed loop with the
controller's own solver (its solver wrapped to keep every problem); the kept sequence is then
solved again by ProxQP alone (``solve_floor``: one dense QP, ``update`` + ``solve``) with each
``proxsuite.proxqp.InitialGuess`` and dense backend, and with the preconditioner recomputed
at every update. Printed: iterations (median, p99, max), time (median, p99), failed solves,
and the largest difference of the accelerations (the vdot part of x) from the controller's
own solutions (the forces are left out: their internal part is set only by the 1e-6
regularisation, so the tolerance lets them move by newtons). Nothing in the library
is changed: the guess that wins is for the solver's owner to adopt.
"""

import argparse
import os
import sys

import numpy as np

from controller_pkg.qp.proxsuite_build import proxsuite  # the build QP_REPRODUCIBLE asks for

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_constraint_types import (  # noqa: E402 - the benchmark's own folder
    SKIP,
    cases,
    closed_loop,
    scene,
    solve_floor,
)

from controller_pkg.robot_model import RobotModel  # noqa: E402

DEFAULT_CASES = (
    "base",
    "joint_position/adaptive_gains/active",
    "bench_controller_step set",
    "relative_velocity/velocity_damper/active",
    "relative_velocity/viability/active",
    "distance/adaptive_gains/active",
    "distance/viability/active",
    "cartesian_box/velocity_damper/active",
    "joint_position+joint_velocity/adaptive_gains/idle",
    "joint_position+joint_velocity/adaptive_gains/active",
)
IG = proxsuite.proxqp.InitialGuess
BE = proxsuite.proxqp.dense.DenseBackend
VARIANTS = (
    ("COLD_START_WITH_PREVIOUS_RESULT (ours)",
     {"guess": IG.COLD_START_WITH_PREVIOUS_RESULT, "backend": BE.PrimalDualLDLT}),
    ("WARM_START_WITH_PREVIOUS_RESULT, PrimalDualLDLT",
     {"guess": IG.WARM_START_WITH_PREVIOUS_RESULT, "backend": BE.PrimalDualLDLT}),
    ("  same, preconditioner updated each cycle",
     {"guess": IG.WARM_START_WITH_PREVIOUS_RESULT, "backend": BE.PrimalDualLDLT,
      "update_preconditioner": True}),
    ("WARM_START (previous x, y, z passed)",
     {"guess": IG.WARM_START, "backend": BE.PrimalDualLDLT, "explicit_warm_start": True}),
    ("EQUALITY_CONSTRAINED_INITIAL_GUESS",
     {"guess": IG.EQUALITY_CONSTRAINED_INITIAL_GUESS, "backend": BE.PrimalDualLDLT}),
    ("NO_INITIAL_GUESS",
     {"guess": IG.NO_INITIAL_GUESS, "backend": BE.PrimalDualLDLT}),
    ("WARM_START_WITH_PREVIOUS_RESULT, PrimalLDLT",
     {"guess": IG.WARM_START_WITH_PREVIOUS_RESULT, "backend": BE.PrimalLDLT}),
    ("EQUALITY_CONSTRAINED_INITIAL_GUESS, PrimalLDLT",
     {"guess": IG.EQUALITY_CONSTRAINED_INITIAL_GUESS, "backend": BE.PrimalLDLT}),
    ("WARM_START_WITH_PREVIOUS_RESULT, Automatic",
     {"guess": IG.WARM_START_WITH_PREVIOUS_RESULT, "backend": BE.Automatic}),
)


def main() -> None:
    """Replay each case, then re-solve its problems with every variant."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--cases", nargs="*", default=list(DEFAULT_CASES))
    args = parser.parse_args()
    robot = RobotModel.jvrc1()
    sc = scene(robot)
    by_name = {c.name: c for c in cases(robot, sc)}
    print(f"load {os.getloadavg()[0]:.2f}")
    for name in args.cases:
        first = closed_loop(robot, sc, by_name[name], args.steps)
        rep = closed_loop(robot, sc, by_name[name], args.steps, inputs=first["inputs"],
                          keep=True)
        problems = rep["problems"]
        print(f"\n{name}: {len(problems)} problems, shape (n, n_eq, n_in) "
              f"{problems[0].shape}; caps max_iter {rep['max_iter']}, max_iter_in "
              f"{rep['max_iter_in']}; controller's failures {first['failures']}, iterations "
              f"median "
              f"{np.median(first['iterations']):.0f}, max {first['iterations'].max()}")
        print(f"  {'variant':<56}{'it med':>7}{'p99':>6}{'max':>6}{'ms med':>8}{'p99':>7}"
              f"{'fail':>5}{'max |dvdot|':>12}")
        nv = problems[0].layout.nv
        ref = None
        for label, kw in VARIANTS:
            out = solve_floor(problems, rep["max_iter"], rep["eps_abs"], rep["max_iter_in"], **kw)
            if ref is None:
                ref = out["x"]
            it, t = out["iterations"][SKIP:], out["time"][SKIP:] * 1e3
            dx = float(np.max(np.abs(out["x"][:, :nv] - ref[:, :nv])))
            print(f"  {label:<56}{np.median(it):>7.0f}{np.percentile(it, 99):>6.0f}"
                  f"{it.max():>6}{np.median(t):>8.3f}{np.percentile(t, 99):>7.2f}"
                  f"{out['failures']:>5}{dx:>12.1e}", flush=True)


if __name__ == "__main__":
    main()
