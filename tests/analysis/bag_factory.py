"""Real bags for the analysis tests: a short library-level closed loop (sim_bridge's Simulator
and the controller library, no ROS), written in the rosbag2 layout like the recorder's."""

import functools
from pathlib import Path

import numpy as np
import yaml

from controller_pkg.config import build_controller
from controller_pkg.errors import ControllerError
from controller_pkg.parameter_tree import flatten
from controller_pkg.recording import BagWriter, MessageDefinitionSource
from controller_pkg.scenario import parse_scenario
from sim_bridge.parameters import load_robot, simulator_config, validate
from sim_bridge.simulator import Simulator

ROOT = Path(__file__).resolve().parents[2]
TYPES = {
    "/sim/ground_truth/base": "nav_msgs/msg/Odometry",
    "/sim/ground_truth/joints": "sensor_msgs/msg/JointState",
    "/controller/status": "constraint_msgs/msg/ControllerStatus",
    "/controller/constraints": "constraint_msgs/msg/ConstraintStateArray",
    "/clock": "rosgraph_msgs/msg/Clock",
}

#: A small scenario: elbows distance + left shoulder limits, with bound events on both.
SCENARIO = {
    "name": "analysis_test",
    "description": "analysis loader test",
    "duration": 0.6,
    "formulation": "adaptive_gains",
    "formulations": {"adaptive_gains": {"type": "adaptive_gains", "h_d": 0.04}},
    "sim": {"initial_posture": {
        "joints": ["L_HIP_P", "L_KNEE", "L_ANKLE_P", "R_HIP_P", "R_KNEE", "R_ANKLE_P",
                   "L_SHOULDER_R", "R_SHOULDER_R"],
        "positions": [-0.38, 0.72, -0.34, -0.38, 0.72, -0.34, 0.3, -0.3]}},
    "controller": {
        "tasks": {"posture": {"type": "posture", "kp": 10.0}},
        "constraints": {
            # flat pairs, as a ROS params file carries them
            "elbows": {"type": "distance",
                       "pairs": ["WAIST_R_S", "R_ELBOW_P_S", "WAIST_R_S", "L_ELBOW_P_S"],
                       "delta_min": [0.06, 0.06], "formulation": "selected"},
            "left_shoulder": {"type": "joint_position", "joints": ["L_SHOULDER_R"],
                              "formulation": {"type": "adaptive_gains", "h_d": 0.1}},
        },
    },
    "timeline": [
        {"t": 0.2, "bound": "elbows", "row": 0, "value": 0.08, "rate": 0.1},
        {"t": 0.3, "bound": "left_shoulder", "row": 1, "value": 0.5, "rate": 0.0},
    ],
    "analysis": {"noise_floor": 1.0e-3},
}


@functools.cache
def _typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    defs = MessageDefinitionSource()
    for name in ("ConstraintState", "ConstraintStateArray", "ControllerStatus"):
        full = f"constraint_msgs/msg/{name}"
        ts.register(get_types_from_msg(defs.msg_text(full), full))
    return ts


def _time(t, ns):
    return t["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _header(t, ns, frame=""):
    return t["std_msgs/msg/Header"](stamp=_time(t, ns), frame_id=frame)


def messages(ns, sim, robot, result, failures, cycles):
    """The messages of one cycle as {topic: rosbags message}."""
    t = _typestore().types
    gt = sim.ground_truth()
    V3, Q = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"]
    p, o = gt.base_position, gt.base_orientation_xyzw
    cov = np.zeros(36)
    odom = t["nav_msgs/msg/Odometry"](
        header=_header(t, ns, "world"), child_frame_id="base",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
            orientation=Q(x=o[0], y=o[1], z=o[2], w=o[3])), covariance=cov),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=t["geometry_msgs/msg/Twist"](
            linear=V3(*gt.base_linear_velocity), angular=V3(*gt.base_angular_velocity)),
            covariance=cov))
    joints = t["sensor_msgs/msg/JointState"](
        header=_header(t, ns), name=list(sim.joint_names),
        position=np.array(gt.position, float), velocity=np.array(gt.velocity, float),
        effort=np.array(gt.effort, float))
    out = {"/sim/ground_truth/base": odom, "/sim/ground_truth/joints": joints,
           "/clock": t["rosgraph_msgs/msg/Clock"](clock=_time(t, ns))}
    total = result.times.total * 1e6 if result is not None else 0.0
    out["/controller/status"] = t["constraint_msgs/msg/ControllerStatus"](
        header=_header(t, ns), qp_status=0 if result is not None else 2,
        qp_status_text="solved" if result is not None else "primal_infeasible",
        iterations=0, estimate_time_us=0.0, build_time_us=0.0, solve_time_us=0.0,
        total_time_us=total, qp_failures=failures, missed_deadlines=0, cycle_count=cycles,
        mode=0 if result is not None else 1, rejected_inputs=0, measurement_outliers=0,
        measurement_faults=0, guard_activations=0, resets=0, imu_stale=0,
        relaxed_rows=0, relaxed_row_names=[], max_relaxation=0.0, relaxed_cycles=0,
        hard_qp_failures=0, budget_exhausted=0, distance_fallbacks=0)
    if result is not None:
        CS = t["constraint_msgs/msg/ConstraintState"]
        states = []
        for s in result.constraints:
            for i, row in enumerate(s.row_names):
                states.append(CS(
                    name=f"{s.name}/{row}" if len(s.row_names) > 1 else s.name,
                    geometry=s.geometry, formulation=s.formulation, active=bool(s.active[i]),
                    h=float(s.h[i]), hd=float(s.hd[i]), bound=float(s.bound[i]),
                    bound_rate=float(s.bound_rate[i]), kp=float(s.kp[i]), kv=float(s.kv[i]),
                    safety_margin=float(s.h_d[i]), relaxation=float(s.relaxation[i])))
        out["/controller/constraints"] = t["constraint_msgs/msg/ConstraintStateArray"](
            header=_header(t, ns, "world"), states=states)
    return out


def make_run(folder: Path, raw: dict = SCENARIO) -> Path:
    """Run the scenario's closed loop (no timeline but its bound events) and record it.

    Writes ``folder/bag/`` and ``folder/scenario.yaml``; returns ``folder``.
    """
    scenario = parse_scenario(raw)
    values = validate(flatten(scenario.sim))
    robot = load_robot(values)
    sim = Simulator(robot, simulator_config(values, robot.joint_names))
    ctl = build_controller(_flattened_pairs(scenario.controller), robot)
    pairs = {c.geometry.name: c.geometry for c in ctl.builder.constraints}
    t0 = sim.time
    events = [(t0 + e.t, e) for e in scenario.timeline if e.kind == "bound"]
    ts = _typestore()
    defs = MessageDefinitionSource()
    writer = BagWriter(folder / "bag")
    channels = {topic: writer.add_topic(topic, defs.get(ty)) for topic, ty in TYPES.items()}
    failures = 0
    steps = round(scenario.duration / sim.control_period)
    for k in range(steps + 1):
        t, ns = sim.time, sim.time_ns
        for te, e in [x for x in events if x[0] <= t + 1e-9]:
            pairs[e.constraint].bound.set(e.value, e.rate, te, e.row)
            events.remove((te, e))
        joints, imu = sim.read_joints(), sim.read_imu()
        try:
            result = ctl.step(t, joints.position, (imu.orientation_xyzw, imu.angular_velocity))
            sim.set_command(result.command.q, result.command.qd)
        except ControllerError:
            result, failures = None, failures + 1
        for topic, msg in messages(ns, sim, robot, result, failures, k + 1).items():
            writer.write(channels[topic], ns, bytes(ts.serialize_cdr(msg, TYPES[topic])))
        sim.advance()
    writer.close()
    (folder / "scenario.yaml").write_text(yaml.safe_dump(scenario.to_dict(), sort_keys=False))
    return folder


def _flattened_pairs(controller: dict) -> dict:
    """The controller config with flat pairs regrouped (build_controller wants nested)."""
    from controller_pkg.analysis.constraint_replay import regroup_pairs

    out = dict(controller)
    out["constraints"] = {n: regroup_pairs(c) for n, c in controller["constraints"].items()}
    return out


def clock_cdr(ns: int) -> bytes:
    """CDR bytes of a rosgraph_msgs/Clock by rosbags' (exact) encoder."""
    ts = _typestore()
    msg = ts.types["rosgraph_msgs/msg/Clock"](clock=_time(ts.types, ns))
    return bytes(ts.serialize_cdr(msg, "rosgraph_msgs/msg/Clock"))
