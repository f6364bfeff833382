r"""A scenario played in lockstep in this process, without DDS: the nodes' code path, minus ROS.

What the two nodes do in a lockstep run, cycle k (stamp :math:`t_k`), done here by direct calls:

- sim_bridge (``SimBridgeNode._publish_state``): encoders, then IMU, read from sim_bridge's
  :class:`~sim_bridge.simulator.Simulator` (the same noise generator, in the same order), and
  the ground truth of state k;
- qp_controller (``QpControllerNode._cycle``): the timeline events due at :math:`t_k` applied
  first (the same :class:`~controller_pkg.schedule.EventSchedule`: a set-point to its task, a
  bound command to its geometry's :class:`Bound`), then :meth:`Controller.step` of the
  controller that :func:`~controller_pkg.config.build_controller` builds from the scenario's
  ``controller`` section; on a :class:`ControllerError` the last valid command is held and
  the failure counted, as the node does;
- sim_bridge (``LockstepDriver.submit``): the command through the simulator's guard, then one
  control period (``Simulator.advance``).

So a run here and a ``run_scenario`` run differ only by transport (no CDR, no lost or late
message: lockstep already removes timing) and by what the node adds around the library: the
target reach check (``targets.max_distance``), the IMU/joint-state stamp matching (equal stamps
in lockstep) and the node's default tasks (a scenario here must give ``tasks``).
"""

import functools
import time
from dataclasses import dataclass

import numpy as np

from controller_pkg.analysis.ground_truth import GroundTruth
from controller_pkg.analysis.run import robot_for
from controller_pkg.config import build_controller
from controller_pkg.errors import ConfigurationError, ControllerError
from controller_pkg.parameter_tree import flatten
from controller_pkg.scenario import Event, Scenario, node_parameters
from controller_pkg.schedule import EventSchedule, seconds


@dataclass(frozen=True)
class LockstepRun:
    """What one lockstep run produced (ground truth for scoring, the controller's counters).

    Attributes:
        scenario: the scenario played (formulation resolved).
        truth: true states at every control state 0..duration, Pinocchio layout.
        t0: sim time of control state 0 in [s].
        cycles: control cycles run.
        qp_failures: cycles whose step raised (QP or estimation failure): command held.
        first_failure: the first failure's message ("" when none).
        relaxed_cycles: cycles solved by the relaxed QP (the hard one was infeasible).
        max_relaxation: the largest relaxation of a row over the run (0 when none).
        command_rejections: commands the simulator's guard refused (held there).
        step_time_us: controller step durations in [us], shape (cycles,) (NaN when failed).
        wall_time: wall-clock duration of the run in [s].
    """

    scenario: Scenario
    truth: GroundTruth
    t0: float
    cycles: int
    qp_failures: int
    first_failure: str
    relaxed_cycles: int
    max_relaxation: float
    command_rejections: int
    step_time_us: np.ndarray
    wall_time: float


@functools.cache
def _sim_robot(key: tuple):
    from sim_bridge.parameters import load_robot

    return load_robot(dict(key))


def _freeze(values: dict) -> tuple:
    return tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in values.items()))


def _apply_event(e: Event, tasks: dict, constraints: dict):
    """The action the node's callback schedules for a timeline event."""
    if e.kind == "bound":
        return lambda t: constraints[e.constraint].geometry.bound.set(e.value, e.rate, t, e.row)
    target = dict(e.joints) if e.kind == "posture" else np.asarray(e.point, dtype=float)
    return lambda _t: tasks[e.task].set_target(target)


def run_lockstep(scenario: Scenario) -> LockstepRun:
    """Play ``scenario`` in lockstep (module docstring) and return its ground truth.

    Raises:
        ConfigurationError: bad sim or controller parameters (naming the parameter), or a
            scenario without tasks.
    """
    from sim_bridge.errors import CommandRejected, SimulatorConfigurationError
    from sim_bridge.parameters import simulator_config, validate
    from sim_bridge.simulator import Simulator

    if not (scenario.controller.get("tasks") or {}):
        raise ConfigurationError("controller.tasks", "a lockstep run needs the tasks given "
                                 "(the node's default tasks are not applied here)")
    sim_params = flatten(node_parameters("sim_bridge", scenario.sim)["sim_bridge"]
                         ["ros__parameters"])
    try:
        values = validate(sim_params)
        sim_robot = _sim_robot(_freeze({k: v for k, v in values.items()
                                        if k.startswith(("robot.", "initial_posture."))}))
        sim = Simulator(sim_robot, simulator_config(values, sim_robot.joint_names))
    except SimulatorConfigurationError as exc:
        raise ConfigurationError(f"sim.{exc.parameter}", str(exc)) from exc
    robot = robot_for(scenario)
    controller = build_controller(scenario.controller, robot)
    tasks = {t.name: t for t in controller.builder.tasks}
    constraints = {p.name: p for p in controller.builder.constraints}
    t0_ns = sim.time_ns
    schedule = EventSchedule()
    for e in scenario.timeline:
        schedule.push(t0_ns + round(e.t * 1e9), t0_ns, f"{e.kind} at {e.t} s",
                      _apply_event(e, tasks, constraints))
    steps = round(scenario.duration / sim.control_period)
    n = len(robot.joint_names)
    t = np.empty(steps + 1)
    q = np.empty((steps + 1, 7 + n))
    v = np.empty((steps + 1, 6 + n))
    step_us = np.full(steps + 1, np.nan)
    failures, rejections, first = 0, 0, ""
    relaxed, max_relaxation = 0, 0.0
    wall0 = time.perf_counter()
    for k in range(steps + 1):
        gt = sim.ground_truth()
        t[k] = seconds(sim.time_ns)
        q[k, :3], q[k, 3:7], q[k, 7:] = gt.base_position, gt.base_orientation_xyzw, gt.position
        v[k, :3], v[k, 3:6], v[k, 6:] = (gt.base_linear_velocity, gt.base_angular_velocity,
                                         gt.velocity)
        for t_due, _what, apply in schedule.due(sim.time_ns):
            apply(t_due)
        joints, imu = sim.read_joints(), sim.read_imu()
        quat = imu.orientation_xyzw / np.linalg.norm(imu.orientation_xyzw)
        try:
            result = controller.step(t[k], joints.position, (quat, imu.angular_velocity))
            command = result.command
            step_us[k] = 1e6 * result.times.total
            if result.relaxation is not None:
                relaxed += 1
                max_relaxation = max(max_relaxation, float(np.max(result.relaxation,
                                                                  initial=0.0)))
        except ControllerError as exc:
            failures += 1
            first = first or f"t = {t[k] - t[0]:.3f} s: {exc}"
            command = controller.hold()
        if command is not None:
            try:
                sim.set_command(command.q, command.qd)
            except CommandRejected:
                rejections += 1
        if k < steps:
            sim.advance()
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    truth = GroundTruth(t, q, v, tuple(robot.joint_names))
    return LockstepRun(scenario, truth, seconds(t0_ns), steps + 1, failures, first, relaxed,
                       max_relaxation, rejections, step_us, time.perf_counter() - wall0)
