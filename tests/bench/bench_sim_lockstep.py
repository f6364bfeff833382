"""Benchmark: sim-seconds per wall-second of sim_bridge in lockstep over DDS (not a test).

The sim_bridge node runs in a child process (its console script's module, default parameters
unless overridden); this process runs an instant-answering controller that echoes every state's
stamp in a command holding the initial posture. The rate is measured from the stamps received.

    source ros_ws/env.sh
    python tests/bench/bench_sim_lockstep.py [--runs 5] [--duration 5] [-p name:=value ...]

Target: at least 10 sim-s per wall-s on the 2-core development machine.
"""

import argparse
import os
import statistics
import subprocess
import sys
import time

import rclpy
from sensor_msgs.msg import JointState

from controller_pkg.ros.executors import make_executor


def _answer_run(duration: float, extra_params: list[str], executor_kind: str,
                ) -> tuple[float, dict]:
    cmd = [sys.executable, "-m", "sim_bridge.sim_bridge_node", "--ros-args",
           "--log-level", "warn"]
    for p in extra_params:
        cmd += ["-p", p]
    child = subprocess.Popen(cmd, env=os.environ.copy())
    node = rclpy.create_node("bench_answerer")
    pub = node.create_publisher(JointState, "joint_commands", 10)
    command = JointState()
    samples = []  # (wall, stamp_ns)

    def on_state(msg: JointState) -> None:
        if not command.name:
            command.name = list(msg.name)
            command.position = msg.position  # hold the first measured posture
        command.header.stamp = msg.header.stamp
        pub.publish(command)
        samples.append((time.perf_counter(),
                        msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec))

    node.create_subscription(JointState, "joint_states", on_state, 10)
    executor = make_executor(executor_kind)
    executor.add_node(node)
    try:
        start = time.monotonic()
        while (not samples and time.monotonic() - start < 60
               and child.poll() is None):  # start-up, discovery
            executor.spin_once(timeout_sec=0.1)
        if not samples:
            raise RuntimeError(f"sim_bridge published no state (exit code {child.poll()})")
        warm = time.monotonic()
        while time.monotonic() - warm < 0.5:  # warm-up
            executor.spin_once(timeout_sec=0.1)
        first = len(samples) - 1
        end = time.monotonic() + duration
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        (w0, s0), (w1, s1) = samples[first], samples[-1]
        rate = (s1 - s0) * 1e-9 / (w1 - w0)
        return rate, {"states": len(samples) - first, "wall_s": w1 - w0}
    finally:
        executor.remove_node(node)
        node.destroy_node()
        child.terminate()
        try:
            child.wait(timeout=10)
        except subprocess.TimeoutExpired:
            child.kill()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--duration", type=float, default=5.0, help="wall seconds per run")
    parser.add_argument("--executor", default="events", choices=("events", "single_threaded"),
                        help="executor of both processes")
    parser.add_argument("-p", dest="params", action="append", default=[],
                        help="sim_bridge parameter override, name:=value")
    args = parser.parse_args()
    rclpy.init()
    try:
        rates = []
        for run in range(args.runs):
            rate, info = _answer_run(args.duration, [f"executor:={args.executor}", *args.params],
                                     args.executor)
            rates.append(rate)
            print(f"run {run + 1}: {rate:.2f} sim-s per wall-s ({info['states']} states in "
                  f"{info['wall_s']:.2f} s)", flush=True)
        print(f"median: {statistics.median(rates):.2f} sim-s per wall-s over {args.runs} runs "
              f"(min {min(rates):.2f}, max {max(rates):.2f}; target >= 10)")
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
