"""Benchmark: the floor of a lockstep loop over DDS, two rclpy processes doing no work.

A "sim" process publishes the messages the simulator publishes each cycle and waits for one
answer; an "echo" process answers each state at once with a command of the controller's size
(and, with ``--loop-traffic``, also publishes as many other messages as the controller does).
Neither computes anything, so the round trip is what rclpy, the executor and Fast DDS cost a
cycle on this machine: the lockstep closed loop (bench_closed_loop.py) cannot beat
``dt / round trip``, and the state-to-command latency cannot be below the one-way half.
Both processes use the nodes' executor (:func:`controller_pkg.ros.executors.make_executor`),
the project's Fast DDS profile and QoS (reliable, depth 10), raw (serialized) publish and
subscriptions. Prints round trip median / p99, the real-time factor bound at the loop's dt and
each process's CPU time per cycle.

    python tests/bench/bench_transport_floor.py [--cycles 4000] [--runs 3] [--loop-traffic]
"""

import argparse
import os
import resource
import subprocess
import sys
import time

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from constraint_msgs.msg import ConstraintStateArray, ControllerStatus
from controller_pkg.ros.executors import make_executor, quiet_garbage_collector

DT = 0.005  # the loop's control period [s]
N_JOINTS = 44  # JVRC-1's actuated joints (the state's and the command's length)
QOS = QoSProfile(depth=10)


def joint_state(n: int) -> bytes:
    return serialize_message(JointState(name=[f"joint_{i:02d}" for i in range(n)],
                                        position=[0.1] * n, velocity=[0.2] * n,
                                        effort=[0.3] * n))


def sim_messages(loop_traffic: bool) -> list[tuple[type, str, bytes]]:
    """What the simulator publishes a cycle: state and IMU (+ clock and ground truth)."""
    out = [(JointState, "/joint_states", joint_state(N_JOINTS)),
           (Imu, "/imu", serialize_message(Imu()))]
    if loop_traffic:
        out += [(Clock, "/clock", serialize_message(Clock())),
                (Odometry, "/sim/ground_truth/base", serialize_message(Odometry())),
                (JointState, "/sim/ground_truth/joints", joint_state(N_JOINTS))]
    return out


def controller_messages(loop_traffic: bool) -> list[tuple[type, str, bytes]]:
    """The command (+ status, constraint states and estimated base, published each cycle)."""
    out = [(JointState, "/joint_commands", joint_state(N_JOINTS))]
    if loop_traffic:
        out += [(ControllerStatus, "/controller/status", serialize_message(ControllerStatus())),
                (ConstraintStateArray, "/controller/constraints",
                 serialize_message(ConstraintStateArray())),
                (Odometry, "/controller/estimated_base", serialize_message(Odometry()))]
    return out


def cpu_seconds() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def echo(loop_traffic: bool) -> None:
    """Answer each state at once with the command (stamped like the state) and the rest."""
    rclpy.init()
    node = rclpy.create_node("floor_echo")
    pubs = [(node.create_publisher(t, name, QOS), data)
            for t, name, data in controller_messages(loop_traffic)]
    command_pub, command = pubs[0]

    def on_state(data: bytes):
        command_pub.publish(command[:4] + data[4:12] + command[12:])
        for pub, other in pubs[1:]:
            pub.publish(other)

    node.create_subscription(JointState, "/joint_states", on_state, QOS, raw=True)
    executor = make_executor()
    executor.add_node(node)
    quiet_garbage_collector()
    print("ready", flush=True)
    t0, c0 = time.perf_counter(), cpu_seconds()
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    print(f"echo cpu {cpu_seconds() - c0:.3f} s over {time.perf_counter() - t0:.3f} s",
          flush=True)


def drive(cycles: int, loop_traffic: bool) -> dict:
    """Publish a state (and the rest), spin until its command; time each round trip."""
    node = rclpy.create_node("floor_sim")
    pubs = [(node.create_publisher(t, name, QOS), data)
            for t, name, data in sim_messages(loop_traffic)]
    state_pub, state = pubs[0]
    answered = {"k": -1}

    def on_command(data: bytes):
        answered["k"] = int.from_bytes(data[8:12], "little")

    node.create_subscription(JointState, "/joint_commands", on_command, QOS, raw=True)
    executor = make_executor()
    executor.add_node(node)
    deadline = time.monotonic() + 20.0  # matched both ways: answers come back
    k = 0
    while answered["k"] < 0 and time.monotonic() < deadline:
        state_pub.publish(state[:8] + k.to_bytes(4, "little") + state[12:])
        executor.spin_once(timeout_sec=0.05)
    if answered["k"] < 0:
        raise RuntimeError("the echo process never answered (discovery failed?)")
    quiet_garbage_collector()
    trips = np.empty(cycles)
    c0 = cpu_seconds()
    for k in range(1, cycles + 1):
        t = time.perf_counter()
        state_pub.publish(state[:8] + k.to_bytes(4, "little") + state[12:])
        for pub, other in pubs[1:]:
            pub.publish(other)
        while answered["k"] != k:
            executor.spin_once(timeout_sec=1.0)
        trips[k - 1] = time.perf_counter() - t
    cpu = cpu_seconds() - c0
    executor.shutdown()
    node.destroy_node()
    return {"trips": trips, "cpu": cpu / cycles}


def one_run(cycles: int, loop_traffic: bool) -> dict:
    child = subprocess.Popen(
        [sys.executable, __file__, "--echo"] + (["--loop-traffic"] if loop_traffic else []),
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=os.environ)
    try:
        assert child.stdout.readline().strip() == "ready"
        out = drive(cycles, loop_traffic)
    finally:
        child.send_signal(2)
        tail, _ = child.communicate(timeout=10)
    for line in tail.splitlines():
        if line.startswith("echo cpu"):
            out["echo_cpu_total"] = float(line.split()[2])
    out["echo_cpu"] = out.get("echo_cpu_total", float("nan")) / cycles
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=4000)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--loop-traffic", action="store_true",
                        help="also the loop's other messages (clock, ground truth, status, "
                             "constraint states), not only state, IMU and command")
    parser.add_argument("--echo", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo:
        echo(args.loop_traffic)
        return
    rclpy.init()
    what = "loop traffic" if args.loop_traffic else "state + IMU -> command"
    print(f"transport floor ({what}), {args.cycles} cycles a run, load "
          f"{os.getloadavg()[0]:.1f}")
    print(f"{'run':>4}{'trip med ms':>13}{'p99 ms':>8}{'max ms':>8}{'RTF bound':>11}"
          f"{'sim CPU us':>12}{'echo CPU us':>13}")
    meds, p99s = [], []
    for r in range(args.runs):
        out = one_run(args.cycles, args.loop_traffic)
        trips = out["trips"][100:] * 1e3  # the first cycles warm the caches
        med, p99 = float(np.median(trips)), float(np.percentile(trips, 99))
        meds.append(med)
        p99s.append(p99)
        print(f"{r:>4}{med:>13.3f}{p99:>8.3f}{trips.max():>8.2f}{DT * 1e3 / med:>11.1f}"
              f"{out['cpu'] * 1e6:>12.0f}{out['echo_cpu'] * 1e6:>13.0f}")
    print(f"median of runs: round trip {np.median(meds):.3f} ms (p99 {np.median(p99s):.3f}), "
          f"real-time factor bound {DT * 1e3 / np.median(meds):.1f}x at dt {DT * 1e3:g} ms; "
          f"load {os.getloadavg()[0]:.1f}")
    rclpy.shutdown()


if __name__ == "__main__":
    main()
