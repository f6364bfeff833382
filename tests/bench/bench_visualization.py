"""Benchmark of what the viewer topics cost: ``python tests/bench/bench_visualization.py``.

Runs the kinematic closed loop of ``bench_controller_step`` (JVRC-1, its constraints: two
distance pairs, CoM polygon, every joint's limits, relative velocity) and times, per call, what
the nodes add after each cycle's command is out: the controller's /tf of the estimated links
(link poses from the cycle's Pinocchio data + CDR patch), its /controller/markers (markers from
the cycle's constraint states + rclpy messages + serialization) and the simulator's /tf from its
true state (MuJoCo kinematics + link poses + CDR patch + publish). Prints medians and p99, the cost
per 200 Hz control cycle at the default rates (/tf 50 Hz, markers 10 Hz) and its ratio to the
controller step's median, and the same for the simulator against its control period
(``Simulator.advance``: 5 physics steps).
"""

import argparse
import time

import numpy as np
import pinocchio as pin
from bench_controller_step import config
from rclpy.serialization import serialize_message

from controller_pkg.config import build_controller
from controller_pkg.ros.marker_messages import marker_array
from controller_pkg.ros.tf_serializer import TfSerializer
from controller_pkg.visualization import ConstraintMarkers, LinkPoses


def _stats(samples) -> tuple[float, float]:
    a = np.asarray(samples[10:]) * 1e6
    return float(np.median(a)), float(np.percentile(a, 99))


def main() -> None:
    """Run and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=600)
    args = parser.parse_args()
    robot, cfg = config(True, "adaptive_gains")
    ctl = build_controller(cfg, robot)
    links = LinkPoses(robot)
    tf_bytes = TfSerializer("world", ["estimated/" + n for n in links.names])
    markers = ConstraintMarkers(robot, ctl.builder.constraints, ctl.builder.contacts)
    q = robot.q_reference.copy()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    foot = ctl.builder.contacts[0]
    q[2] = -(data.oMi[foot.joint_id] * foot.joint_to_sole).translation[2]
    v = np.zeros(robot.nv)
    t = {k: [] for k in ("step", "tf", "markers_build", "markers_msg")}
    n_markers = 0
    for k in range(args.steps):
        res = ctl.step(k * ctl.dt, q[7:], (q[3:7], v[3:6]))
        t["step"].append(res.times.total)
        states = res.constraints  # the node builds these for /controller/constraints anyway
        t0 = time.perf_counter()
        poses = links.from_data(ctl.kin.data)
        tf_bytes.serialize(1, 2, poses.positions, poses.orientations)
        t1 = time.perf_counter()
        built = markers.build(ctl.kin, states)
        t2 = time.perf_counter()
        serialize_message(marker_array(_stamp(), built))
        t3 = time.perf_counter()
        t["tf"].append(t1 - t0)
        t["markers_build"].append(t2 - t1)
        t["markers_msg"].append(t3 - t2)
        n_markers = len(built)
        q = pin.integrate(robot.model, q, v * ctl.dt + 0.5 * res.vdot * ctl.dt**2)
        v = v + res.vdot * ctl.dt
    print(f"JVRC-1, {args.steps} cycles, {len(links.names)} links, {n_markers} markers")
    print(f"{'part':<34}{'median us':>10}{'p99 us':>10}")
    rows = {"controller step (for scale)": t["step"], "controller /tf (poses + CDR)": t["tf"],
            "markers: build (library)": t["markers_build"],
            "markers: MarkerArray + serialize": t["markers_msg"]}
    med = {}
    for name, samples in rows.items():
        med[name], p99 = _stats(samples)
        print(f"{name:<34}{med[name]:>10.1f}{p99:>10.1f}")
    per_cycle = med["controller /tf (poses + CDR)"] / 4 + (
        med["markers: build (library)"] + med["markers: MarkerArray + serialize"]) / 20
    print(f"controller, per 200 Hz cycle at /tf 50 Hz + markers 10 Hz: {per_cycle:.1f} us "
          f"({100 * per_cycle / med['controller step (for scale)']:.1f} % of the step's median)")
    sim_period, sim_tf = _simulator(robot, links, tf_bytes, args.steps)
    print(f"{'sim advance (for scale)':<34}{sim_period[0]:>10.1f}{sim_period[1]:>10.1f}")
    print(f"{'sim /tf (poses + CDR + publish)':<34}{sim_tf[0]:>10.1f}{sim_tf[1]:>10.1f}")
    print(f"simulator, per 200 Hz state at /tf 50 Hz: {sim_tf[0] / 4:.1f} us "
          f"({100 * sim_tf[0] / 4 / sim_period[0]:.1f} % of Simulator.advance's median)")


def _simulator(robot, links, tf_bytes, steps: int) -> tuple:
    """(median, p99) [us] of Simulator.advance and of one /tf publication of the true state."""
    import rclpy

    from sim_bridge.parameters import simulator_config, validate
    from sim_bridge.simulator import Simulator
    from tf2_msgs.msg import TFMessage

    sim = Simulator(robot, simulator_config(validate({}), robot.joint_names))
    rclpy.init()
    node = rclpy.create_node("bench_visualization")
    pub = node.create_publisher(TFMessage, "/bench_tf", 10)
    advance, publish = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        sim.advance()
        t1 = time.perf_counter()
        poses = links.compose(*sim.joint_frame_poses())
        pub.publish(tf_bytes.serialize(1, 2, poses.positions, poses.orientations))
        t2 = time.perf_counter()
        advance.append(t1 - t0)
        publish.append(t2 - t1)
    node.destroy_node()
    rclpy.try_shutdown()
    return _stats(advance), _stats(publish)


def _stamp():
    from builtin_interfaces.msg import Time

    return Time(sec=1, nanosec=2)


if __name__ == "__main__":
    main()
