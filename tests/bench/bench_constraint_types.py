"""Iterations and step time per constraint type, and the step's floor: ``python
tests/bench/bench_constraint_types.py [--steps 2000] [--cases joint_position] [--rounds 3]``.

Each case adds one constraint type (or the joint-position + joint-velocity pair the issue
names) to the base tasks of ``bench_controller_step`` (posture + right hand reaching
[0.25, -0.15, 0.1] m away) with one formulation, in the same kinematic closed loop
(``Controller.step``, its vdot integrated as the next state, encoders and IMU made from it).
Every type runs ``idle`` (bounds far away: the rows exist, few activate) and ``active``
(targets pushing into the bounds: a posture target past the joint limits, a box face in the
hand's way, a CoM polygon edge in front of the CoM, velocity limits at 5 %...). The last case
is ``bench_controller_step``'s own constraint set.

Per case: inequality rows, steps with an enforced row, ProxQP iterations (median, p99, max,
and the mean as a multiple of the base case's), step time (median, p99), and the floor: the
same run replayed with the solver wrapped to keep each built problem, then Pinocchio alone
(the least calls that fill what ``update_kinematics`` + ``update_dynamics`` give the QP) on the
estimated states and ProxQP alone (a dense QP with our settings, ``update`` + ``solve``, warm
started as ours) on the kept problems; ``step / floor`` is the step's median over the sum of
the two medians (target <= 2). ``--rounds N`` times the step (replayed) and the floors N
times, alternately, and pools them: the machine is shared, and a single pass of each is at
the mercy of whatever else runs then (the ``load`` column is the 1-min load after the case).

Only the public API is used: ``build_controller``, ``Controller.step``, ``StepResult``,
``Controller.solver`` (wrapped) and the ``QpProblem`` it is given.
"""

import argparse
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from controller_pkg.config import build_controller
from controller_pkg.qp.proxsuite_build import proxsuite  # the build QP_REPRODUCIBLE asks for
from controller_pkg.robot_model import RobotModel

DT = 0.005
PAIRS = [["WAIST_R_S", "L_ELBOW_P_S"], ["WAIST_R_S", "R_ELBOW_P_S"]]
FORMULATIONS = ("adaptive_gains", "velocity_damper", "viability")
#: activation margins per geometry, in its unit (velocity-kind geometries have none)
H_D = {"joint_position": 0.1, "distance": 0.04, "com_polygon": 0.02, "cartesian_box": 0.05,
       "field_of_view": 0.1, "joint_velocity": 0.1, "relative_velocity": 0.04}
HAND_OFFSET = (0.25, -0.15, 0.10)
#: steps left out at the start of each run (solver initialisation)
SKIP = 10


@dataclass
class Case:
    """One run: constraints (name -> config) and the task targets that load them."""

    name: str
    constraints: dict
    hand_offset: tuple = HAND_OFFSET
    posture_target: dict = field(default_factory=dict)


@dataclass
class Scene:
    """Where things are at the initial state (to place bounds and targets)."""

    q0: np.ndarray
    hand: np.ndarray
    com: np.ndarray
    camera: pin.SE3


def scene(robot: RobotModel) -> Scene:
    """The reference posture with the soles on the ground, and its hand, CoM and camera."""
    model, data = robot.model, robot.model.createData()
    q = robot.q_reference.copy()
    pin.framesForwardKinematics(model, data, q)
    sole = np.mean([data.oMf[robot.frame_id(f)].translation[2]
                    for f in ("L_ANKLE_P_S", "R_ANKLE_P_S")]) - 0.1077
    q[2] -= sole
    pin.framesForwardKinematics(model, data, q)
    return Scene(q, data.oMf[robot.frame_id("r_wrist")].translation.copy(),
                 pin.centerOfMass(model, data, q).copy(),
                 data.oMf[robot.frame_id("dcamera")].copy())


def geometry(kind: str, robot: RobotModel, sc: Scene, active: bool) -> tuple[dict, dict]:
    """(geometry config, task targets) of one constraint type, idle or active."""
    joints = list(robot.joint_names)
    hand = sc.hand
    targets = {}
    if kind == "joint_position":
        cfg = {"joints": joints}
        if active:  # elbows and right shoulder roll held 0.01 rad inside their upper
            # limits (targets past them are refused), the hand at the edge of its reach: its
            # task pulls the elbow straight (0.45 m out, the kinematic loop stretches the knees
            # past their limits and most QPs are infeasible)
            upper = {n: robot.limits.q_max[robot.joint_index(n)] - 0.01
                     for n in ("R_ELBOW_P", "R_SHOULDER_R", "L_ELBOW_P")}
            targets["posture_target"] = upper
            targets["hand_offset"] = (0.35, -0.20, 0.10)
    elif kind == "joint_velocity":
        cfg = {"joints": joints, "scale": 0.05 if active else 1.0}
    elif kind in ("distance", "relative_velocity"):
        cfg = {"pairs": PAIRS}
        cfg.update({"delta_min": [0.06, 0.06]} if kind == "distance"
                   else {"min_rate": [-0.05, -0.05]})
        if active:  # the right hand across the belly: the elbow comes to the torso
            targets["hand_offset"] = (0.05, 0.30, 0.05)
    elif kind == "com_polygon":
        x0 = sc.com[0]
        front = x0 + (0.015 if active else 0.075)
        cfg = {"vertices": [[x0 - 0.075, -0.1], [front, -0.1], [front, 0.1],
                            [x0 - 0.075, 0.1]]}
        if active:
            targets["hand_offset"] = (0.40, -0.10, 0.10)
    elif kind == "cartesian_box":
        goal = hand + np.asarray(HAND_OFFSET)
        upper = goal + (np.array([-0.10, 0.5, -0.05]) if active else 0.3)
        cfg = {"frame": "R_WRIST_Y_S", "lower": (hand - 0.3).tolist(), "upper": upper.tolist()}
    elif kind == "field_of_view":
        axis = sc.camera.rotation[:, 2]
        angle = 0.35 if active else 0.0
        rot = pin.exp3(np.array([0.0, 0.0, angle]))
        cfg = {"frame": "dcamera", "target": (sc.camera.translation + rot @ axis).tolist(),
               "half_angle": 0.40}
    else:
        raise ValueError(kind)
    return cfg, targets


def cases(robot: RobotModel, sc: Scene) -> list[Case]:
    """The benchmark's cases (see the module docstring)."""
    out = [Case("base", {})]
    kinds = ("joint_position", "joint_velocity", "distance", "com_polygon", "cartesian_box",
             "relative_velocity", "field_of_view")
    for mode in ("idle", "active"):
        active = mode == "active"
        for kind in (*kinds, "joint_position+joint_velocity"):
            for form in FORMULATIONS:
                cons, targets = {}, {}
                for part in kind.split("+"):
                    cfg, t = geometry(part, robot, sc, active)
                    cfg = {"type": part, **cfg,
                           "formulation": {"type": form, "h_d": H_D[part]}}
                    cons[part] = cfg
                    targets.update(t)
                out.append(Case(f"{kind}/{form}/{mode}", cons, **targets))
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_controller_step import config as bench_config

    _, bcfg = bench_config(True, "adaptive_gains")
    out.append(Case("bench_controller_step set", bcfg["constraints"]))
    return out


def controller_config(robot: RobotModel, sc: Scene, case: Case) -> dict:
    """The controller config of a case: bench_controller_step's tasks plus its constraints."""
    return {
        "dt": DT,
        "tasks": {
            "posture": {"type": "posture", "kp": 10.0, "target": case.posture_target or None},
            "right_hand": {"type": "frame_position", "frame": "r_wrist", "kp": 50.0,
                           "weight": 100.0,
                           "target": (sc.hand + np.asarray(case.hand_offset)).tolist()},
        },
        "constraints": case.constraints,
    }


def follow_command(model: pin.Model, q: np.ndarray, v: np.ndarray, res, dt: float):
    """The kinematic robot's next (q, v): the joints at the command sent, the base by vdot.

    The joints follow the guarded command (q*, qd*) as stiff position servos do, not the QP's
    accelerations: when the command guard clamps a command (speed, step, leash), a robot
    moves as clamped. Integrating the QP's vdot instead moved the joints past their speed
    limits, the encoder gate then replaced those samples by its predictions, the estimate
    left the "robot", and the re-synchronisation after the gate's fault put the wrist 9 cm
    past a box face (``cartesian_box/velocity_damper/active`` with an unsaturated hand
    task: 251 of 400 steps failed, 0 when following the command). The floating base has no
    actuator: it moves by the QP's base accelerations.
    """
    base = np.zeros(model.nv)
    base[:6] = v[:6] * dt + 0.5 * res.vdot[:6] * dt * dt
    q = pin.integrate(model, q, base)
    q[7:] = res.command.q
    v = np.concatenate([v[:6] + res.vdot[:6] * dt, res.command.qd])
    return q, v

class RecordingSolver:
    """Wraps a controller's solver: notes the problem's shape, keeps copies when asked."""

    def __init__(self, inner, keep: bool):
        self.inner, self.keep = inner, keep
        self.problems = []
        self.shape = None
        self.last = None

    def solve(self, problem):
        """Note (and maybe keep) the problem, then solve it with the wrapped solver."""
        self.shape = problem.shape
        self.last = problem  # the builder's arrays: valid until the next build
        if self.keep:
            self.problems.append(problem.copy())
        return self.inner.solve(problem)

    def __getattr__(self, name):
        return getattr(self.inner, name)


def closed_loop(robot: RobotModel, sc: Scene, case: Case, steps: int, inputs=None,
                keep: bool = False) -> dict:
    """Run a case's closed loop, or replay its recorded ``inputs`` (keeping the problems and
    the estimated states with ``keep``)."""
    ctl = build_controller(controller_config(robot, sc, case), robot)
    model = robot.model
    recorder = ctl.solver = RecordingSolver(ctl.solver, keep=keep)
    q, v = sc.q0.copy(), np.zeros(robot.nv)
    rec = {k: [] for k in ("time", "iterations", "enforced", "inputs", "q", "v")}
    failures, kinds = 0, {}
    for k in range(steps):
        if inputs is None:
            sample = (k * DT, q[7:].copy(), (q[3:7].copy(), v[3:6].copy()))
        else:
            sample = inputs[k]
        t0 = time.perf_counter()
        try:
            res = ctl.step(*sample)
        except Exception as exc:  # noqa: BLE001 - counted and reported
            rec["time"].append(time.perf_counter() - t0)
            failures += 1
            text = str(exc)
            kind = (text.split("QPSolverOutput.", 1)[1].split(maxsplit=1)[0]
                    if "QPSolverOutput." in text else type(exc).__name__)
            kinds[kind] = kinds.get(kind, 0) + 1
            kinds.setdefault("first at step", k)
            rec["inputs"].append(sample)
            if inputs is None:  # the node holds its last command: the robot stops there
                v = np.zeros(robot.nv)
            continue
        rec["time"].append(time.perf_counter() - t0)
        rec["iterations"].append(res.qp_iterations)
        rec["inputs"].append(sample)
        if inputs is None:
            rec["enforced"].append(sum(int(np.sum(c.active)) for c in res.constraints))
            q, v = follow_command(model, q, v, res, DT)
        elif keep:
            rec["q"].append(res.state.q.copy())
            rec["v"].append(res.state.v.copy())
    out = {k: np.asarray(val[SKIP:]) for k, val in rec.items() if k not in ("inputs", "q", "v")}
    hard = getattr(recorder.inner, "hard", recorder.inner)  # the RelaxingSolver's ProxQP
    out.update(failures=failures, failure_kinds=kinds, inputs=rec["inputs"], q=rec["q"],
               v=rec["v"],
               n_in=recorder.shape[2] if recorder.shape else 0,
               max_iter=getattr(hard, "max_iter", 200),
               eps_abs=getattr(hard, "eps_abs", 1e-6),
               max_iter_in=getattr(hard, "max_iter_in", None),
               problems=recorder.problems)
    return out


def time_kinematics(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> float:
    """Time [s] of the Pinocchio calls that fill what the QP reads, at one state (q, v).

    Placements, joint Jacobians and their time variation, velocities and accelerations at
    vdot = 0, frame placements, M, nle, CoM with its velocity, drift and Jacobian: one
    ``computeAllTerms`` plus the Jacobians' time variation, the frames and the CoM drift.
    """
    t0 = time.perf_counter()
    pin.computeAllTerms(model, data, q, v)
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    pin.updateFramePlacements(model, data)
    pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
    return time.perf_counter() - t0


def kinematics_floor(robot: RobotModel, qs, vs) -> np.ndarray:
    """Per-state times [s] of :func:`time_kinematics` on the states (qs, vs)."""
    model, data = robot.model, robot.model.createData()
    return np.array([time_kinematics(model, data, q, v) for q, v in zip(qs, vs, strict=True)])


class FloorSolver:
    """ProxQP alone, problem after problem: ``update`` + ``solve`` of one dense QP.

    Initialised on the first problem (and again when the shape changes or a solve fails) and
    solved from the equality-constrained guess, then updated and solved from ``guess``;
    iteration caps and initial guess as the controller's (``max_iter_in``
    None: ProxSuite's default). With ``explicit_warm_start`` the previous (x, y, z) is passed
    to ``solve`` (the ``WARM_START`` guess); ``update_preconditioner`` is passed to
    ``update``.
    """

    def __init__(self, max_iter: int, eps_abs: float, max_iter_in: int | None = None,
                 guess=proxsuite.proxqp.InitialGuess.COLD_START_WITH_PREVIOUS_RESULT,
                 backend=proxsuite.proxqp.dense.DenseBackend.PrimalDualLDLT,
                 explicit_warm_start: bool = False, update_preconditioner: bool = False):
        self.max_iter, self.eps_abs, self.max_iter_in = max_iter, eps_abs, max_iter_in
        self.guess, self.backend = guess, backend
        self.explicit_warm_start = explicit_warm_start
        self.update_preconditioner = update_preconditioner
        self.failures = 0
        self._qp, self._shape, self._prev = None, None, None

    def solve(self, p) -> tuple[float, int, np.ndarray]:
        """(time [s], iterations, x) of one problem ``p`` (a QpProblem)."""
        ig = proxsuite.proxqp.InitialGuess
        t0 = time.perf_counter()
        qp = self._qp
        fresh = qp is None or p.shape != self._shape
        if fresh:
            qp = self._qp = proxsuite.proxqp.dense.QP(*p.shape, dense_backend=self.backend)
            qp.settings.eps_abs, qp.settings.eps_rel = self.eps_abs, 0.0
            qp.settings.max_iter, qp.settings.verbose = self.max_iter, False
            if self.max_iter_in is not None:
                qp.settings.max_iter_in = self.max_iter_in
            # the first solve from the equality-constrained guess, as the controller's: a
            # "previous result" would be the results' uninitialised memory
            qp.settings.initial_guess = ig.EQUALITY_CONSTRAINED_INITIAL_GUESS
            qp.init(p.H, p.g, p.A, p.b, p.C, p.l, p.u)
            self._shape = p.shape
        else:
            qp.update(p.H, p.g, p.A, p.b, p.C, p.l, p.u,
                      update_preconditioner=self.update_preconditioner)
        if self.explicit_warm_start and self._prev is not None:
            qp.solve(*self._prev)
        else:
            qp.solve()
        if fresh:
            qp.settings.initial_guess = self.guess
        elapsed = time.perf_counter() - t0
        res = qp.results
        if res.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED:
            self.failures += 1
            self._qp, self._prev = None, None
        else:
            self._prev = (res.x.copy(), res.y.copy(), res.z.copy())
        return elapsed, int(res.info.iter), res.x.copy()


def solve_floor(problems, max_iter: int, eps_abs: float, max_iter_in: int | None = None,
                **options) -> dict:
    """:class:`FloorSolver` (``options``: its keywords) on a sequence of problems.

    Returns:
        dict: ``time`` (N,) [s], ``iterations`` (N,), ``failures``, ``x`` (N, n).
    """
    solver = FloorSolver(max_iter, eps_abs, max_iter_in, **options)
    times, iters, xs = zip(*(solver.solve(p) for p in problems), strict=True)
    return {"time": np.array(times), "iterations": np.array(iters, dtype=int),
            "failures": solver.failures, "x": np.asarray(xs)}


def run_case(robot: RobotModel, sc: Scene, case: Case, steps: int, floor: bool,
             rounds: int = 1) -> dict:
    """The timed run and, with ``floor``, its replay and the floor timings.

    With ``rounds`` > 1, the step (replayed on the recorded inputs) and the two floors are
    timed again, alternately, ``rounds - 1`` more times; all times are pooled.
    """
    out = closed_loop(robot, sc, case, steps)
    if not floor:
        return out
    rep = closed_loop(robot, sc, case, steps, inputs=out["inputs"], keep=True)
    kin, sol, step = [], [], [out["time"]]
    for r in range(rounds):
        if r:
            step.append(closed_loop(robot, sc, case, steps, inputs=out["inputs"])["time"])
        kin.append(kinematics_floor(robot, rep["q"], rep["v"])[SKIP:])
        sol.append(solve_floor(rep["problems"], rep["max_iter"], rep["eps_abs"],
                               rep["max_iter_in"])["time"][SKIP:])
    out["time"] = np.concatenate(step)
    out["kin_floor"], out["solve_floor"] = np.concatenate(kin), np.concatenate(sol)
    return out


def stats(x: np.ndarray, scale: float = 1.0) -> tuple[float, float]:
    """(median, p99) of x times scale."""
    return float(np.median(x) * scale), float(np.percentile(x, 99) * scale)


def main() -> None:
    """Run the cases and print one line each."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--cases", default="", help="only cases whose name contains this")
    parser.add_argument("--no-floor", action="store_true", help="skip the floor replays")
    parser.add_argument("--rounds", type=int, default=1,
                        help="alternations of step replay / kinematics floor / solve floor")
    args = parser.parse_args()
    robot = RobotModel.jvrc1()
    sc = scene(robot)
    selected = [c for c in cases(robot, sc) if args.cases in c.name or c.name == "base"]
    print(f"JVRC-1, {args.steps} steps a case (first {SKIP} left out), tasks posture + right "
          f"hand; load {os.getloadavg()[0]:.2f}")
    head = (f"{'case':<52}{'rows':>5}{'enf%':>5}{'fail':>5}{'it med':>7}{'p99':>5}{'max':>5}"
            f"{'x base':>7}{'step ms':>8}{'p99':>6}")
    if not args.no_floor:
        head += f"{'kin ms':>7}{'qp ms':>6}{'step/floor':>11}"
    head += f"{'load':>6}"
    print(head)
    base_mean = None
    t_start = time.perf_counter()
    failed = []
    for case in selected:
        out = run_case(robot, sc, case, args.steps, not args.no_floor, args.rounds)
        it = out["iterations"]
        mean = float(np.mean(it)) if it.size else float("nan")
        if base_mean is None:
            base_mean = mean
        step_med, step_p99 = stats(out["time"], 1e3)
        enforced = 100.0 * float(np.mean(out["enforced"] > 0)) if out["enforced"].size else 0
        line = (f"{case.name:<52}{out['n_in']:>5}{enforced:>5.0f}{out['failures']:>5}"
                f"{np.median(it):>7.0f}{np.percentile(it, 99):>5.0f}{it.max():>5}"
                f"{mean / base_mean:>7.1f}{step_med:>8.3f}{step_p99:>6.2f}")
        if not args.no_floor:
            kin, qp = np.median(out["kin_floor"]) * 1e3, np.median(out["solve_floor"]) * 1e3
            line += f"{kin:>7.3f}{qp:>6.3f}{step_med / (kin + qp):>11.2f}"
        line += f"{os.getloadavg()[0]:>6.2f}"
        print(line, flush=True)
        if out["failures"]:
            failed.append(f"{case.name}: {out['failure_kinds']}")
    if failed:
        print("failed steps (status: count; the kinematic loop then stops the robot, v = 0, as "
              "a held command would):\n  " + "\n  ".join(failed))
    print(f"wall {time.perf_counter() - t_start:.0f} s; load {os.getloadavg()[0]:.2f} "
          "(1-min average; 2 cores shared)")


if __name__ == "__main__":
    main()
