"""Benchmark: the closed loop over DDS, sim_bridge and qp_controller as separate processes.

Prints the lockstep real-time factor (sim seconds per wall second) and the state-to-command
latency seen by an observer process (time from receiving state k to receiving the command that
answers it), median and p99. Targets: real-time factor >= 3, latency p99 <= 2 ms.

    python tests/bench/bench_closed_loop.py [--seconds 10] [--runs 3]
"""

import argparse
import os
import shutil
import signal
import subprocess
import tempfile
import time

import numpy as np
import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState


class Observer(Node):
    """Receive times of states and commands by stamp, and the sim clock."""

    def __init__(self):
        super().__init__("bench_observer")
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.state_t, self.cmd_t = {}, {}
        self.sim_time = 0.0
        self.create_subscription(JointState, "/joint_states", self.on_state, qos)
        self.create_subscription(JointState, "/joint_commands", self.on_cmd, qos)
        self.create_subscription(Clock, "/clock", self.on_clock, qos)

    @staticmethod
    def key(msg):
        return (msg.header.stamp.sec, msg.header.stamp.nanosec)

    def on_state(self, msg):
        self.state_t.setdefault(self.key(msg), time.perf_counter())

    def on_cmd(self, msg):
        self.cmd_t.setdefault(self.key(msg), time.perf_counter())

    def on_clock(self, msg):
        self.sim_time = msg.clock.sec + 1e-9 * msg.clock.nanosec


def run_once(seconds: float, folder: str) -> dict:
    params = os.path.join(folder, "sim.yaml")
    with open(params, "w") as f:
        yaml.safe_dump({"sim_bridge": {"ros__parameters": {"mode": "lockstep"}}}, f)
    procs = [
        subprocess.Popen([shutil.which("sim_bridge"), "--ros-args", "--params-file", params],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
        subprocess.Popen([shutil.which("qp_controller")],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
    ]
    node = Observer()
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 60.0
        while node.sim_time < 1.5 and time.monotonic() < deadline:  # started and running
            ex.spin_once(timeout_sec=0.05)
        t0_wall, t0_sim = time.perf_counter(), node.sim_time
        while node.sim_time < t0_sim + seconds and time.monotonic() < deadline + 20 * seconds:
            ex.spin_once(timeout_sec=0.05)
        wall, sim = time.perf_counter() - t0_wall, node.sim_time - t0_sim
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        ex.remove_node(node)
        node.destroy_node()
    lat = np.array([node.cmd_t[k] - t for k, t in node.state_t.items() if k in node.cmd_t])
    return {"rtf": sim / wall, "latency": lat}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=10.0, help="sim seconds per run")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    rclpy.init()
    rtfs, lats = [], []
    with tempfile.TemporaryDirectory() as folder:
        for i in range(args.runs):
            r = run_once(args.seconds, folder)
            rtfs.append(r["rtf"])
            lats.append(r["latency"])
            print(f"run {i}: real-time factor {r['rtf']:.2f}x, latency median "
                  f"{1e3 * np.median(r['latency']):.2f} ms, p99 "
                  f"{1e3 * np.percentile(r['latency'], 99):.2f} ms "
                  f"({r['latency'].size} states)")
    allat = np.concatenate(lats)
    print(f"closed loop over DDS (2 processes, lockstep): real-time factor median "
          f"{np.median(rtfs):.2f}x (target >= 3); state-to-command latency median "
          f"{1e3 * np.median(allat):.2f} ms, p99 {1e3 * np.percentile(allat, 99):.2f} ms "
          f"(target p99 <= 2 ms)")
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
