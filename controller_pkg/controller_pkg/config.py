"""Building a :class:`Controller` from a plain dict (the ROS node passes its YAML parameters).

Schema (every key optional unless marked; ranges are checked, errors name the parameter)::

    dt: 0.005                       # control period [s], (0, 1]
    estimator:
      yaw: kinematics               # kinematics | imu
      base_velocity: gyro           # gyro | contact_jacobian | finite_difference; gyro keeps
                                    # the base rate consistent with the IMU tilt when ankles flex
      velocity_cutoff_hz: 0.0       # joint velocity low-pass [Hz], >= 0 (0: none)
      ground_height: 0.0            # [m]
      initial_base_xy: [0.0, 0.0]   # [m]
      imu_tilt_tolerance: 0.0873    # IMU vs feet vertical [rad] before an outlier (0: off)
    qp:
      eliminate_torque: true        # x = [vdot, f] (fast) or [vdot, tau, f]
      regularization: {vdot: 1.0e-6, tau: 0.0, force: 1.0e-6}   # >= 0
      eps_abs: 1.0e-6               # > 0
      max_iter: 20                  # outer iterations, >= 1
      max_iter_in: 10               # inner iterations per outer one, >= 1
      relax: true                   # an infeasible QP is relaxed by priority (else: hold)
      time_budget: 0.8              # the solves of a cycle end within this fraction of dt,
                                    # [0, 1] (0: the iteration caps alone): each solve's
                                    # iterations capped by a deterministic cost model
                                    # (qp.solve_budget), and by the wall clock in real time
      wall_clock: auto              # auto | on | off: the wall clock caps too (auto: in real
                                    # time, build_controller's realtime: the node's unless
                                    # its `lockstep` parameter is true)
      settle_cycles: 20             # relaxed cycles before the hard QP is tried again
    contacts:                       # default: JVRC-1's two feet
      left_foot: {frame: L_ANKLE_P_S, sole_center: [0.038, 0, -0.1077],
                  sole_half_size: [0.099, 0.042], mu: 0.7, gamma: 10.0}
    tasks:                          # name -> task; type required
      posture: {type: posture, kp: 10.0, kd: null, weight: 1.0,
                joint_weights: {"*_KNEE": 30.0}, target: {L_KNEE: 0.7}}
      right_hand: {type: frame_position, frame: r_wrist, kp: 50.0, weight: 100.0,
                   target: [0.3, -0.3, 0.9],       # target null: hold the current one
                   max_error: 0.05}                # PD error saturated at this norm, > 0;
                                                   # default: reach / 16 (JVRC-1 4.8 cm) for
                                                   # position and CoM tasks, 0.3 rad for
                                                   # orientation ones
      head: {type: frame_orientation, frame: NECK_P_S, target: [0, 0, 0, 1]}
      com: {type: com, axes: [0, 1], kp: 10.0, target: null}
    constraints:                    # name -> geometry fields + formulation
      left_shoulder: {type: joint_position, joints: [L_SHOULDER_R, L_SHOULDER_P],
                      formulation: {type: adaptive_gains, h_d: 0.1,
                                    activation: auto},  # auto | binding | margin; auto:
                                            # the geometry's rule (margin for com_polygon
                                            # and balance, binding for the others)
                      priority: 1}          # when relaxed: 1 first; default by geometry
                                            # (joint limits 1, balance 2, com_polygon 3,
                                            # others 4)
    balance:                        # CoM in the feet's support polygon (on by default)
      enabled: true
      margin: 0.02                  # inward [m], >= 0
      priority: 2                   # when the QP is relaxed, >= 1
      formulation: {type: adaptive_gains, h_d: 0.03}
    base_orientation:               # the base held at its (re)start orientation (on by default)
      enabled: true
      kp: 10.0                      # [1/s^2]; kd default critical
      weight: 1000.0                # 10x a frame task's usual 100 (build_base_orientation)
    joint_limits:                   # every joint in its URDF limits (on by default); joints a
      enabled: true                 # joint_position constraint bounds are left to it
      margin: 0.0                   # inward [rad], >= 0 (0: where the guard clips)
      priority: 1                   # when the QP is relaxed, >= 1
      formulation: {type: adaptive_gains, h_d: 0.1}
    safety:                         # see controller_pkg.safety
      leash: 0.2                    # largest |q* - q_measured| [rad], > 0
      velocity_limit: 0.0           # [rad/s] for joints whose URDF limit is 0 (0: none)
      gate: {max_acceleration: 1000.0,   # unexplained joint acceleration [rad/s^2], > 0
             noise: 0.002,               # encoder noise allowance [rad], >= 0
             max_consecutive: 20}        # outliers in a row that make a fault, >= 1
"""

from collections.abc import Mapping
from functools import partial

import numpy as np
import pinocchio as pin

from controller_pkg.constraints import GEOMETRIES
from controller_pkg.constraints.com_polygon import ComPolygon
from controller_pkg.constraints.joint_position_bounds import JointPositionBounds
from controller_pkg.constraints.support_polygon import SupportPolygon
from controller_pkg.constraints.validation import get_bool, get_choice, get_float
from controller_pkg.contacts.foot_contact import (
    JVRC1_SOLE_CENTER,
    JVRC1_SOLE_HALF_SIZE,
    FootContact,
)
from controller_pkg.controller import Controller
from controller_pkg.errors import ConfigurationError, ControllerError
from controller_pkg.estimator.kinematic_inertial_estimator import (
    BASE_VELOCITY_SOURCES,
    YAW_SOURCES,
    Anchor,
    KinematicInertialEstimator,
)
from controller_pkg.formulations import FORMULATIONS
from controller_pkg.params_file import unknown_key_message
from controller_pkg.qp.constraint_pair import ConstraintPair
from controller_pkg.qp.proxqp_solver import ProxQpSolver
from controller_pkg.qp.qp_builder import QpBuilder
from controller_pkg.qp.relaxing_solver import RelaxingSolver
from controller_pkg.qp.solve_budget import SolveBudget
from controller_pkg.robot_model import RobotModel
from controller_pkg.safety import CommandGuard, JointMeasurementGate
from controller_pkg.tasks import JVRC1_POSTURE_WEIGHTS, TASK_TYPES, joint_weights
from controller_pkg.tasks.posture_task import PostureTask

#: JVRC-1's feet, used when the config has no ``contacts``.
JVRC1_CONTACTS = {
    "left_foot": {"frame": "L_ANKLE_P_S"},
    "right_foot": {"frame": "R_ANKLE_P_S"},
}

#: Default error saturation of position and CoM tasks, as a fraction of the robot's reach.
MAX_ERROR_REACH_FRACTION = 1.0 / 16.0
#: Default error saturation of orientation tasks [rad].
MAX_ORIENTATION_ERROR = 0.3

#: Share of dt the QP solves of a cycle may take (``qp.time_budget``).
DEFAULT_TIME_BUDGET = 0.8

#: The top-level keys of a controller configuration.
CONFIG_KEYS = ("dt", "estimator", "qp", "contacts", "tasks", "constraints",
               "balance", "joint_limits", "base_orientation", "safety")


def _section(cfg: Mapping, key: str, where: str, allowed) -> Mapping:
    value = cfg.get(key, {}) if key else cfg
    if value is None:
        value = {}
    name = f"{where}.{key}" if where and key else (key or where)
    if not isinstance(value, Mapping):
        raise ConfigurationError(name, f"must be a mapping, got {type(value).__name__}")
    if allowed is not None:
        unknown = sorted(set(value) - set(allowed))
        if unknown:
            raise ConfigurationError(f"{name}.{unknown[0]}" if name else unknown[0],
                                     unknown_key_message(unknown[0], allowed))
    return value


#: The shared field checks, raising ConfigurationError (not a constraint's error).
_number = partial(get_float, error=ConfigurationError)
_choice = partial(get_choice, error=ConfigurationError)
_bool = partial(get_bool, error=ConfigurationError)


def _gain(value, where: str):
    """A gain or weight: a number >= 0 or a list of them."""
    arr = np.asarray(value, dtype=object)
    items = [value] if arr.ndim == 0 else list(np.ravel(arr))
    for x in items:
        if isinstance(x, bool) or not isinstance(x, int | float) or not np.isfinite(x) or x < 0:
            raise ConfigurationError(where, f"must be >= 0 (a number or a list), got {value!r}")
    return value


def reach(robot: RobotModel) -> float:
    """The robot's reach [m]: the farthest frame from its CoM at the reference posture."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_reference)
    com = pin.centerOfMass(robot.model, data, robot.q_reference)
    return max(float(np.linalg.norm(f.translation - com)) for f in data.oMf)


def default_max_error(robot: RobotModel, kind: str) -> float | None:
    """A task's error saturation when its config gives none (see ``Task.set_max_error``).

    Position and CoM tasks: ``MAX_ERROR_REACH_FRACTION`` of the robot's :func:`reach` (JVRC-1:
    0.76 m, so 4.8 cm: a far target pulls at P 0.048 at most, which the feet can hold);
    orientation tasks: ``MAX_ORIENTATION_ERROR``; posture: None (its targets are checked
    against the joint limits instead).
    """
    if kind in ("frame_position", "com"):
        return MAX_ERROR_REACH_FRACTION * reach(robot)
    if kind == "frame_orientation":
        return MAX_ORIENTATION_ERROR
    return None


def build_tasks(robot: RobotModel, cfg: Mapping):
    """Tasks from ``{name: {type, ...}}``."""
    tasks = []
    for name, tcfg in _section(cfg, "tasks", "", None).items():
        where = f"tasks.{name}"
        tcfg = _section(tcfg, "", where, None)
        kind = _choice(tcfg, "type", where, tuple(TASK_TYPES))
        common = ("type", "kp", "kd", "weight", "target", "max_error")
        kw = {}
        for key in ("kp", "kd", "weight"):
            if tcfg.get(key) is not None:
                kw[key] = _gain(tcfg[key], f"{where}.{key}")
        if kind == "posture":
            _section(tcfg, "", where, (*common, "joint_weights", "default_joint_weight"))
            patterns = tcfg.get("joint_weights", JVRC1_POSTURE_WEIGHTS
                                if robot.n_joints == 32 and "WAIST_Y" in robot.joint_names
                                else {})
            patterns = _section({"w": patterns}, "w", where, None)
            default = _number(tcfg, "default_joint_weight", where, 1.0, low=0.0)
            jw = joint_weights(robot, patterns, default)
            task = PostureTask(name, robot, target=tcfg.get("target"), joint_weight=jw, **kw)
        elif kind in ("frame_position", "frame_orientation"):
            _section(tcfg, "", where, (*common, "frame"))
            if "frame" not in tcfg:
                raise ConfigurationError(f"{where}.frame", "required (a frame name)")
            task = TASK_TYPES[kind](name, robot, tcfg["frame"], target=tcfg.get("target"), **kw)
        else:
            _section(tcfg, "", where, (*common, "axes"))
            task = TASK_TYPES[kind](name, robot, target=tcfg.get("target"),
                                    axes=tcfg.get("axes", (0, 1, 2)), **kw)
        default = default_max_error(robot, kind)
        if tcfg.get("max_error") is not None or default is not None:
            task.set_max_error(_number({k: v for k, v in tcfg.items() if v is not None},
                                       "max_error", where, default, low=0.0, low_open=True))
        tasks.append(task)
    return tasks


#: Gains of the default base orientation task: the posture's kp, ten times the weight of the
#: frame and CoM tasks' usual 100 (``build_base_orientation``).
BASE_ORIENTATION = {"kp": 10.0, "weight": 1000.0}


def root_body_frame(robot: RobotModel) -> str:
    """The frame of the body the floating base moves (JVRC-1 ``base_link``).

    Raises:
        ConfigurationError: the model has no body on its floating base.
    """
    name = next((f.name for f in robot.model.frames
                 if f.parentJoint == 1 and f.type == pin.FrameType.BODY), None)
    if name is None:
        raise ConfigurationError("base_orientation", "the model has no body frame on its "
                                 "floating base: set base_orientation.enabled false")
    return name


def build_base_orientation(robot: RobotModel, cfg: Mapping, tasks) -> list:
    """The default base orientation task (``base_orientation``): the base held upright.

    Without it nothing in the QP asks for the base's orientation (the posture task holds
    the joints only), so a frame target the arm cannot reach (its joints at their limits, the
    hand on a distance bound) is served through the floating base: the robot leans until
    balance binds (``hand_into_torso``: 5.5 deg, the CoM 42 mm back onto the heels' margin).
    The task holds the base's orientation at the (re)start, pulling back with kp x angle.

    Its weight is ten times a frame task's usual 100: at 100 (TSID's humanoid set-ups weight
    the root orientation as the CoM) an unsaturated hand target across the body (the
    campaign's ``collision_frame`` into the other arm's elbow: the shoulder roll at its
    inward limit, the distance bound on the pair) rolled the pelvis through the hips, 10-20
    deg with the feet flat and the controller's estimate tracking it (a commanded lean, not
    a tipping foot), until the CoM stood over one foot and the robot fell, with every
    formulation (seed 0 ``collision_frame_019``; ``tests/campaign/
    test_balance_under_constraints.py``). At 1000 the hand is served by the arm and the
    waist, the pelvis stays within 2.5 deg.
    """
    section = _section(cfg, "base_orientation", "", ("enabled", "kp", "kd", "weight"))
    if not _bool(section, "enabled", "base_orientation", True):
        return []
    if any(t.name == "base_orientation" for t in tasks):
        raise ConfigurationError("tasks.base_orientation", "the name is taken by the default "
                                 "base orientation task: rename it or set "
                                 "base_orientation.enabled false")
    gains = {k: _gain(section[k], f"base_orientation.{k}") if k in section else v
             for k, v in (*BASE_ORIENTATION.items(), ("kd", None))}
    task = TASK_TYPES["frame_orientation"]("base_orientation", robot, root_body_frame(robot),
                                           **gains)
    task.set_max_error(MAX_ORIENTATION_ERROR)
    return [task]


def build_contacts(robot: RobotModel, cfg: Mapping):
    """Foot contacts from ``{name: {frame, sole_center?, sole_half_size?, mu?, gamma?}}``."""
    contacts = []
    section = cfg.get("contacts") or JVRC1_CONTACTS
    for name, ccfg in _section({"c": section}, "c", "contacts", None).items():
        where = f"contacts.{name}"
        ccfg = _section(ccfg, "", where, ("frame", "sole_center", "sole_half_size", "mu",
                                          "gamma"))
        if "frame" not in ccfg:
            raise ConfigurationError(f"{where}.frame", "required (the foot link's frame)")
        contacts.append(FootContact(
            name, robot, ccfg["frame"],
            sole_center=ccfg.get("sole_center", JVRC1_SOLE_CENTER),
            sole_half_size=ccfg.get("sole_half_size", JVRC1_SOLE_HALF_SIZE),
            mu=_number(ccfg, "mu", where, 0.7, low=0.0, low_open=True),
            gamma=_number(ccfg, "gamma", where, 10.0, low=0.0),
        ))
    return contacts


def build_constraints(robot: RobotModel, cfg: Mapping):
    """Geometry x formulation pairs from ``{name: {type, ..., formulation: {type, ...}}}``."""
    pairs = []
    for name, ccfg in _section(cfg, "constraints", "", None).items():
        where = f"constraints.{name}"
        ccfg = dict(_section(ccfg, "", where, None))
        priority = _priority(ccfg.pop("priority", None), where)
        kind = _choice(ccfg, "type", where, tuple(GEOMETRIES))
        fcfg = _section(ccfg, "formulation", where, None)
        fkind = _choice(fcfg, "type", f"{where}.formulation", tuple(FORMULATIONS))
        geometry = GEOMETRIES[kind].from_config(name, robot, ccfg)
        fargs = {k: v for k, v in fcfg.items() if k != "type"}
        formulation = FORMULATIONS[fkind].from_config(fargs, f"{where}.formulation")
        pairs.append(_pair(geometry, formulation, priority))
    return pairs


def _pair(geometry, formulation, priority: int | None) -> ConstraintPair:
    """The constraint, its formulation suited to its geometry (``Formulation.suit``)."""
    formulation.suit(geometry)
    return ConstraintPair(geometry, formulation, priority)


def _priority(value, where: str) -> int | None:
    """A constraint's relaxation priority: an integer >= 1, or None for its default."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigurationError(f"{where}.priority",
                                 f"an integer >= 1 (1 most important), got {value!r}")
    return value


#: Fields of a default constraint's section (``balance``, ``joint_limits``).
DEFAULT_CONSTRAINT_KEYS = ("enabled", "margin", "formulation", "priority")
#: Formulation of the default joint-limit rows: the paper's IV-B shoulder limits'.
JOINT_LIMITS_FORMULATION = {"type": "adaptive_gains", "h_d": 0.1}
#: Inward margin of the default joint-limit rows [rad]: 0, the QP's bounds are the command
#: guard's (IV-A drives the shoulder rolls to 5 mrad inside theirs).
JOINT_LIMITS_MARGIN = 0.0


def _default_constraint(cfg: Mapping, key: str, formulation: Mapping):
    """A default constraint's section: (section, formulation, priority), or None if disabled.

    Raises:
        ConfigurationError: a bad field, or a user constraint with the default's name.
    """
    section = _section(cfg, key, "", DEFAULT_CONSTRAINT_KEYS)
    if not _bool(section, "enabled", key, True):
        return None
    if key in _section(cfg, "constraints", "", None):
        raise ConfigurationError(f"constraints.{key}", f"the name is taken by the default "
                                 f"{key} constraint: rename it or set {key}.enabled false")
    fcfg = dict(_section(section, "formulation", key, None) or formulation)
    fkind = _choice(fcfg, "type", f"{key}.formulation", tuple(FORMULATIONS))
    fargs = {k: v for k, v in fcfg.items() if k != "type"}
    return (section, FORMULATIONS[fkind].from_config(fargs, f"{key}.formulation"),
            _priority(section.get("priority"), key))


def build_balance(robot: RobotModel, cfg: Mapping, contacts) -> list[ConstraintPair]:
    """The default balance constraint (``balance``): CoM in the support polygon of the feet."""
    default = _default_constraint(cfg, "balance", {"type": "adaptive_gains", "h_d": 0.03})
    if default is None or not contacts:
        return []
    section, formulation, priority = default
    geometry = SupportPolygon("balance", robot, contacts,
                              _number(section, "margin", "balance", 0.02, low=0.0))
    return [_pair(geometry, formulation, priority)]


def build_joint_limits(robot: RobotModel, cfg: Mapping,
                       constraints: list[ConstraintPair]) -> list[ConstraintPair]:
    """The default joint-limit constraint (``joint_limits``): every joint in its URDF limits.

    The QP then never plans through a joint the command guard will clip. A joint that a
    user's ``joint_position`` constraint bounds is left to it (its margin, its formulation:
    one pair of rows a joint), as is a joint without finite limits.
    """
    default = _default_constraint(cfg, "joint_limits", JOINT_LIMITS_FORMULATION)
    if default is None:
        return []
    section, formulation, priority = default
    bounded = {j for p in constraints if isinstance(p.geometry, JointPositionBounds)
               for j in p.geometry.joints}
    lim = robot.limits
    joints = [n for n, lo, hi in zip(robot.joint_names, lim.q_min, lim.q_max, strict=True)
              if n not in bounded and np.isfinite(lo) and np.isfinite(hi)]
    if not joints:
        return []
    margin = _number(section, "margin", "joint_limits", JOINT_LIMITS_MARGIN, low=0.0)
    geometry = JointPositionBounds("joint_limits", robot, joints, margin=margin)
    return [_pair(geometry, formulation, priority)]


def keep_com_polygons_within_reach(robot: RobotModel, constraints, contacts) -> None:
    """Tie each CoM polygon to the feet's support polygon (balance's, or the bare feet's).

    Raises:
        ConstraintDefinitionError: a CoM polygon shares no point with it.
    """
    polygons = [p.geometry for p in constraints if type(p.geometry) is ComPolygon]
    if not polygons or not contacts:
        return
    feet = next((p.geometry for p in constraints if isinstance(p.geometry, SupportPolygon)),
                None) or SupportPolygon("feet", robot, contacts, margin=0.0)
    for polygon in polygons:
        polygon.keep_within_reach(feet)


def build_controller(cfg: Mapping, robot: RobotModel | None = None, *,
                     realtime: bool = False) -> Controller:
    """A controller from a config dict (see the module docstring); default robot JVRC-1.

    Args:
        cfg: the configuration.
        robot: the robot model (default JVRC-1).
        realtime: the controller runs in real time (a robot, a simulator paced by the wall
            clock): the wall clock caps the QP solves too (``qp.wall_clock: auto``). False,
            the default (tests, lockstep runs): the solves are capped by the deterministic
            cost model alone, so the commands do not depend on the machine's load. The node
            passes True unless its ``lockstep`` parameter says otherwise.

    Raises:
        ConfigurationError: (or a subclass) naming the parameter and its allowed range.
    """
    cfg = _section(cfg, "", "", CONFIG_KEYS)
    robot = robot or RobotModel.jvrc1()
    dt = _number(cfg, "dt", "", 0.005, low=0.0, high=1.0, low_open=True)
    try:
        tasks = build_tasks(robot, cfg)
        tasks += build_base_orientation(robot, cfg, tasks)
        contacts = build_contacts(robot, cfg)
        constraints = build_constraints(robot, cfg)
        constraints += build_balance(robot, cfg, contacts)
        constraints += build_joint_limits(robot, cfg, constraints)
        keep_com_polygons_within_reach(robot, constraints, contacts)
    except ConfigurationError:
        raise
    except ControllerError as exc:  # e.g. FrameNotFound from a task or contact
        raise ConfigurationError("config", str(exc)) from exc
    ecfg = _section(cfg, "estimator", "", ("yaw", "base_velocity", "velocity_cutoff_hz",
                                           "ground_height", "initial_base_xy",
                                           "imu_tilt_tolerance"))
    anchors = [Anchor(c.name, robot, c.frame, _sole_offset(robot, c)) for c in contacts]
    estimator = KinematicInertialEstimator(
        robot, anchors,
        yaw=_choice(ecfg, "yaw", "estimator", YAW_SOURCES, "kinematics"),
        base_velocity=_choice(ecfg, "base_velocity", "estimator", BASE_VELOCITY_SOURCES,
                              "gyro"),
        velocity_cutoff_hz=_number(ecfg, "velocity_cutoff_hz", "estimator", 0.0, low=0.0),
        ground_height=_number(ecfg, "ground_height", "estimator", 0.0),
        initial_base_xy=ecfg.get("initial_base_xy", (0.0, 0.0)),
        imu_tilt_tolerance=_number(ecfg, "imu_tilt_tolerance", "estimator", 0.0873, low=0.0,
                                   high=3.14),
    )
    qcfg = _section(cfg, "qp", "", ("eliminate_torque", "regularization", "eps_abs", "max_iter",
                                    "max_iter_in", "relax", "time_budget", "wall_clock",
                                    "settle_cycles"))
    rcfg = _section(qcfg, "regularization", "qp", ("vdot", "tau", "force"))
    reg = tuple(_number(rcfg, k, "qp.regularization", d, low=0.0)
                for k, d in (("vdot", 1e-6), ("tau", 0.0), ("force", 1e-6)))
    elim = _bool(qcfg, "eliminate_torque", "qp", True)
    builder = QpBuilder(robot, tasks, contacts, constraints, dt, eliminate_torque=elim,
                        regularization=reg)
    solver = build_solver(qcfg, dt, realtime)
    guard, gate = build_safety(robot, cfg, dt)
    return Controller(robot, estimator, builder, solver, guard=guard, gate=gate)


def build_solver(qcfg: Mapping, dt: float, realtime: bool = False) -> RelaxingSolver:
    """ProxQP with the relaxation fallback and the solve budget, from the ``qp`` section.

    The wall clock caps the solves too when ``qp.wall_clock`` is on, or auto and the
    controller runs in ``realtime`` (in lockstep it would make the commands depend on the
    machine's load).
    """
    eps_abs = _number(qcfg, "eps_abs", "qp", 1e-6, low=0.0, low_open=True)
    max_iter = int(_number(qcfg, "max_iter", "qp", 20, low=1))
    max_iter_in = int(_number(qcfg, "max_iter_in", "qp", 10, low=1))
    relax = _bool(qcfg, "relax", "qp", True)
    fraction = _number(qcfg, "time_budget", "qp", DEFAULT_TIME_BUDGET, low=0.0, high=1.0)
    wall = _choice(qcfg, "wall_clock", "qp", ("auto", "on", "off"), "auto")
    budget = None if fraction == 0 else SolveBudget(
        fraction * dt, wall_clock=wall == "on" or (wall == "auto" and realtime))
    return RelaxingSolver(partial(ProxQpSolver, eps_abs, max_iter, max_iter_in), relax=relax,
                          budget=budget,
                          settle_cycles=int(_number(qcfg, "settle_cycles", "qp", 20, low=1)))


def build_safety(robot: RobotModel, cfg: Mapping, dt: float):
    """The command guard and the encoder gate from the ``safety`` section."""
    scfg = _section(cfg, "safety", "", ("leash", "velocity_limit", "gate"))
    gcfg = _section(scfg, "gate", "safety", ("max_acceleration", "noise", "max_consecutive"))
    lim = robot.limits
    fallback = _number(scfg, "velocity_limit", "safety", 0.0, low=0.0)
    v_max = np.where(lim.v_max > 0, lim.v_max, fallback)
    if np.any(v_max <= 0):
        missing = [n for n, v in zip(robot.joint_names, v_max, strict=True) if v <= 0]
        raise ConfigurationError("safety.velocity_limit", f"the URDF gives no velocity limit "
                                 f"for {missing[:5]}: set one > 0 [rad/s]")
    guard = CommandGuard(lim.q_min, lim.q_max, v_max, dt,
                         leash=_number(scfg, "leash", "safety", 0.2, low=0.0, low_open=True))
    gate = JointMeasurementGate(
        v_max,
        max_acceleration=_number(gcfg, "max_acceleration", "safety.gate", 1000.0, low=0.0,
                                 low_open=True),
        noise=_number(gcfg, "noise", "safety.gate", 2e-3, low=0.0),
        max_consecutive=int(_number(gcfg, "max_consecutive", "safety.gate", 20, low=1)),
    )
    return guard, gate


def _sole_offset(robot: RobotModel, contact: FootContact) -> np.ndarray:
    """The contact's sole centre in its frame (the estimator anchors at the same point)."""
    f = robot.model.frames[robot.frame_id(contact.frame)]
    return (f.placement.inverse() * contact.joint_to_sole).translation
