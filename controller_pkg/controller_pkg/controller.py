"""The per-cycle step of the closed-loop QP controller: estimate, build, solve, integrate."""

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from controller_pkg.errors import ControllerError
from controller_pkg.estimator.estimator import EstimatedState, ImuReading, StateEstimator
from controller_pkg.fast_init import fast_init
from controller_pkg.kinematics import KinematicsState, update_kinematics
from controller_pkg.qp.qp_builder import QpBuilder
from controller_pkg.qp.qp_solver import QpSolver
from controller_pkg.qp.relaxing_solver import RELAXED_ROW, RelaxingSolver
from controller_pkg.robot_model import RobotModel
from controller_pkg.safety import CommandGuard, JointMeasurementGate


@fast_init
@dataclass(frozen=True)
class JointCommand:
    """Desired actuated-joint state, in the model's joint order.

    Attributes:
        names: joint names, length n.
        q: desired positions q* in [rad], shape (n,), within the joint limits.
        qd: desired velocities qd* in [rad/s], shape (n,).
        tau: torques of the QP solution in [Nm], shape (n,).
    """

    names: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray


@fast_init
@dataclass(frozen=True)
class PhaseTimes:
    """Wall-clock durations of the phases of one step, in [s].

    Attributes:
        estimate: state estimation.
        kinematics: Pinocchio (kinematics, Jacobians, mass matrix, nonlinear effects).
        assembly: tasks, contacts, constraints, QP matrices.
        solve: the QP solve.
        total: the whole step.
    """

    estimate: float
    kinematics: float
    assembly: float
    solve: float
    total: float


@dataclass(frozen=True)
class ConstraintState:
    """One constraint's rows this cycle (for the status messages), shapes (m,).

    Attributes:
        name: constraint name.
        geometry: geometry kind (``geometry_name``).
        formulation: formulation name.
        kind: "position" or "velocity".
        row_names: one name per row.
        active: whether each row was enforced.
        h: constraint values (>= 0 feasible).
        hd: their rates (NaN for velocity kind).
        value: the constrained quantity.
        bound: the bound.
        bound_rate: the bound's rate.
        kp: stiffness Kp in [1/s^2].
        kv: damping Kv in [1/s].
        h_d: activation margin (NaN when the formulation has none).
        relaxation: by how much each row was relaxed this cycle (its violation by the QP's
            accelerations, in the row's units: [unit/s^2] for position kinds, [unit/s] for
            velocity kinds; 0 when it held or the QP needed no relaxation).
    """

    name: str
    geometry: str
    formulation: str
    kind: str
    row_names: tuple[str, ...]
    active: np.ndarray
    h: np.ndarray
    hd: np.ndarray
    value: np.ndarray
    bound: np.ndarray
    bound_rate: np.ndarray
    kp: np.ndarray
    kv: np.ndarray
    h_d: np.ndarray
    relaxation: np.ndarray


@fast_init
@dataclass(frozen=True)
class StepResult:
    """What one controller step produced.

    Attributes:
        t: time of the step in [s].
        command: the joint command.
        times: phase durations.
        constraints: state of every constraint (built when first read; read it before the
            next step, whose build may reuse the rows' arrays).
        qp_status: the solver's status text.
        qp_iterations: solver iterations.
        state: the estimated state the QP was built from.
        vdot: QP accelerations, shape (nv,).
        forces: contact forces, shape (n_forces,) (each in its contact's axes).
        resynchronised: whether the reference was reset to the estimated state this step.
        outliers: joints whose encoder sample the gate replaced by its prediction, (n,) bool.
        guard: the command guard's activations this step (see ``safety.GUARD_KINDS``).
        relaxation: per row of the QP's inequalities (its row form, ``QpProblem.row_form``),
            by how much it was relaxed, shape (n_in,); None when the hard QP was solved (see
            ``qp.RelaxingSolver``).
        relaxed_rows: names of the rows relaxed this step ("<constraint>/<row>", "torque").
    """

    t: float
    command: JointCommand
    times: PhaseTimes
    qp_status: str
    qp_iterations: int
    state: EstimatedState
    vdot: np.ndarray
    forces: np.ndarray
    resynchronised: bool
    outliers: np.ndarray
    guard: tuple[str, ...]
    relaxation: np.ndarray | None
    #: (the constraint pairs, that cycle's (rows, formulation rows), row slices), for
    #: `constraints`
    _records: tuple = field(repr=False, compare=False)

    @cached_property
    def relaxed_rows(self) -> tuple[str, ...]:
        """Names of the rows relaxed this step."""
        if self.relaxation is None:
            return ()
        out = []
        for state in self.constraints:
            out += [f"{state.name}/{r}" for r, v in zip(state.row_names, state.relaxation,
                                                         strict=True) if v > RELAXED_ROW]
        return tuple(out)

    @cached_property
    def constraints(self) -> tuple[ConstraintState, ...]:
        """State of every constraint, built on first access (most cycles publish none)."""
        pairs, evaluated, slices = self._records
        relaxation = self.relaxation
        return tuple(
            ConstraintState(p.name, p.geometry.geometry_name, p.formulation.formulation_name,
                            rows.kind.value, rows.row_names, frows.active, rows.h, rows.hd,
                            rows.value, rows.bound, rows.bound_rate, frows.kp, frows.kv,
                            _margin(p.formulation, rows.h.size),
                            np.zeros(rows.h.size) if relaxation is None
                            else relaxation[block])
            for p, (rows, frows), block in zip(pairs, evaluated, slices, strict=True)
        )


def _margin(formulation, m: int) -> np.ndarray:
    h_d = getattr(formulation, "h_d", None)
    if h_d is None:
        h_d = getattr(formulation, "margin", None)
    if h_d is None:
        return np.full(m, np.nan)
    if isinstance(h_d, float | int):  # the usual scalar margin: np.full is cheaper
        return np.full(m, float(h_d))
    return np.broadcast_to(np.asarray(h_d, dtype=float), (m,)).copy()


class Controller:
    r"""Closed-loop whole-body QP controller for a position-controlled robot.

    Each :meth:`step`: estimate (q, v) from encoders and IMU, update the kinematics and the
    dynamics once, build the QP from that state, solve it, and integrate :math:`\dot v^*` into
    the command, integrated from the previous command (q*, qd* carried), as mc_rtc does,

    .. math:: q^*_{k+1} = q^*_k + \dot q^*_k\,dt + \tfrac12 \ddot q^*\,dt^2, \quad
        \dot q^*_{k+1} = \dot q^*_k + \ddot q^*\,dt

    and re-synchronised to the estimated state at start and after :meth:`hold` (or a failed
    step). Integrating from the estimated state every cycle instead (q* = q + qd dt + ...)
    is not offered: behind a stiff position servo it cancels the servo's damping (qd* = qd)
    and feeds kp dt qd back, so the joints diverge from encoder noise (JVRC-1 fell 0.27 s
    after start; tests/controller/test_closed_loop_1d.py shows it on one joint).

    Around each cycle (see :mod:`controller_pkg.safety`): the encoder sample passes a
    measurement gate first (outliers replaced by a prediction; a run of them on a joint is a
    fault that re-synchronises), and the command passes the guard last (limits, velocity,
    step, leash); the guarded command is also the reference integrated next cycle. A time
    that does not increase (a simulator reset or restart) re-initialises the controller on
    the new state: estimator, gate, guard, solver, formulations.

    Args:
        robot: the robot model.
        estimator: the state estimator.
        builder: the QP builder (tasks, contacts, constraints, dt).
        solver: the QP solver; default ProxQP with the relaxation fallback and no time budget.
        guard: the command guard; default the model's limits, a 0.2 rad leash.
        gate: the encoder gate; default the model's velocity limits.
    """

    def __init__(self, robot: RobotModel, estimator: StateEstimator, builder: QpBuilder,
                 solver: QpSolver | None = None, guard: CommandGuard | None = None,
                 gate: JointMeasurementGate | None = None):
        self.robot, self.estimator, self.builder = robot, estimator, builder
        self.solver = solver or RelaxingSolver()
        # the constraints' rows are the last blocks of the row form's C (what a relaxation
        # reports), in the builder's order
        rows = builder.layout.row_layout
        blocks = rows.in_blocks[len(rows.in_blocks) - len(builder.constraints):]
        self._constraint_slices = tuple(slice(start, stop) for _, start, stop in blocks)
        self.dt = builder.dt
        self.kin = KinematicsState(robot.q_reference.copy(), np.zeros(robot.nv),
                                   robot.model.createData())
        self._q_cmd = None
        self._qd_cmd = None
        self._last = None
        self._resync = True
        self._started = False
        lim = robot.limits
        self.guard = guard or CommandGuard(lim.q_min, lim.q_max, lim.v_max, self.dt)
        self.gate = gate or JointMeasurementGate(lim.v_max)
        self._qdd = None  # the last commanded joint accelerations (the gate's prediction)
        self._t = None

    @property
    def last_command(self) -> JointCommand | None:
        """The last valid command (None before the first successful step)."""
        return self._last

    def reset(self) -> None:
        """Restart on the next state: estimator, gate, guard, solver, formulations, reference.

        The last command is forgotten too: it belongs to the robot state before the restart.
        """
        self.estimator.reset()
        self.solver.reset()
        self.gate.reset()
        self.guard.reset(None)
        self._started = False
        self._resync = True
        self._last = None
        self._qdd = None
        self._t = None

    def counters(self) -> dict[str, int]:
        """The fault counters of the gate, the estimator, the solver and the guard, by name.

        Cumulative over :meth:`reset` (a restart does not erase what happened before it).
        """
        solver, gate = self.solver, self.gate
        return {"measurement_outliers": gate.outlier_count, "measurement_faults": gate.fault_count,
                "imu_outliers": int(getattr(self.estimator, "imu_outliers", 0)),
                "relaxed_cycles": getattr(solver, "relaxed_cycles", 0),
                "hard_qp_failures": getattr(solver, "hard_failures", 0),
                "budget_exhausted": getattr(solver, "budget_exhausted", 0),
                **{f"relaxation.{k}": v for k, v in getattr(solver, "degraded", {}).items()},
                **{f"guard.{k}": v for k, v in self.guard.counts.items()}}

    def hold(self) -> JointCommand | None:
        """Hold the last valid command; the next step re-synchronises the reference."""
        self._resync = True
        return self._last

    def step(self, t: float, joint_positions, imu) -> StepResult:
        """One control cycle at time ``t`` [s].

        Args:
            t: time of the sample in [s].
            joint_positions: encoder positions in [rad], shape (n_joints,), model order.
            imu: an :class:`ImuReading`, or a pair (quaternion xyzw (4,), gyro [rad/s] (3,)).

        Returns:
            StepResult: the command (q*, qd* shape (n_joints,)), times, constraint states.

        Raises:
            EstimationError: bad sensor input. InfeasibleQp: no QP solution. Either way the
                caller holds :attr:`last_command`; the next step re-synchronises.
        """
        try:
            return self._step(t, joint_positions, imu)
        except ControllerError:
            self._resync = True
            raise

    def _step(self, t, joint_positions, imu) -> StepResult:
        t0 = time.perf_counter()
        if not isinstance(imu, ImuReading):
            imu = ImuReading(*imu)
        if self._t is not None and not t > self._t:
            self.reset()  # time went back or stood still: a new run of the robot
        gated = self.gate.check(t, joint_positions, self._qdd)
        if gated.fault.any():
            self._resync = True  # a real jump of the joints: start again from them
        state = self.estimator.estimate(t, gated.q, imu)
        t1 = time.perf_counter()
        kin = update_kinematics(self.robot, self.kin, state.q, state.v, dynamics=True)
        t2 = time.perf_counter()
        resync = self._resync
        if resync or not self._started:
            self.builder.reset(kin)
        problem = self.builder.build(kin, t)
        t3 = time.perf_counter()
        sol = self.solver.solve(problem)
        t4 = time.perf_counter()
        vdot, tau, forces = problem.split(sol.x)
        if resync:
            q_ref, qd_ref = state.q[7:], state.v[6:]
        else:
            q_ref, qd_ref = self._q_cmd, self._qd_cmd
        qdd = vdot[6:]
        dt = self.dt
        guarded = self.guard.apply(q_ref + qd_ref * dt + 0.5 * dt * dt * qdd,
                                   qd_ref + qdd * dt, state.q[7:])
        q_cmd, qd_cmd = guarded.q, guarded.qd
        self._q_cmd, self._qd_cmd = q_cmd, qd_cmd
        self._qdd, self._t = qdd.copy(), float(t)
        self._resync, self._started = False, True
        command = JointCommand(self.robot.joint_names, q_cmd.copy(), qd_cmd.copy(), tau.copy())
        self._last = command
        t5 = time.perf_counter()
        times = PhaseTimes(t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t0)
        return StepResult(float(t), command, times, sol.status, sol.iterations,
                          state, vdot.copy(), forces.copy(), resync, gated.outliers,
                          guarded.activated, sol.relaxation,
                          # the ConstraintState records are built only when read
                          (tuple(self.builder.constraints), problem.constraint_rows,
                           self._constraint_slices))
