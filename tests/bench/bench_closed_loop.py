"""Benchmark: the closed loop over DDS, sim_bridge and qp_controller as separate processes.

Prints the lockstep real-time factor (sim seconds per wall second), the CPU time (user +
system) each process spends per control cycle (the machine's load moves it much less than wall
time) and the state-to-command latency, median and p99: with ``--recorder`` from the bag
(publish time of the command answering state k minus publish time of state k, both stamped by
DDS at the writers: no observer in the path), otherwise as seen by a light observer process
(raw subscriptions, stamps read from the bytes). Targets (issue 10): real-time factor >= 5
(2 processes), >= 3 with the recorder; latency p99 <= 1 ms.

    python tests/bench/bench_closed_loop.py [--seconds 10] [--runs 3] [--recorder]
        [--no-viewer-topics]   # /tf and /controller/markers off, to see what they cost
        [--rt-priority 50]     # sim_bridge and qp_controller under SCHED_FIFO
"""

import argparse
import os
import shutil
import signal
import struct
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from controller_pkg.ros.process_priority import make_realtime


class Observer(Node):
    """Receive times of states and commands by stamp, and the sim clock (raw, no decoding)."""

    def __init__(self, latency: bool = True):
        super().__init__("bench_observer")
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.state_t, self.cmd_t = {}, {}
        self.sim_time = 0.0
        if latency:
            self.create_subscription(JointState, "/joint_states", self.on_state, qos, raw=True)
            self.create_subscription(JointState, "/joint_commands", self.on_cmd, qos, raw=True)
        self.create_subscription(Clock, "/clock", self.on_clock, qos, raw=True)

    def on_state(self, data: bytes):
        self.state_t.setdefault(data[4:12], time.perf_counter())

    def on_cmd(self, data: bytes):
        self.cmd_t.setdefault(data[4:12], time.perf_counter())

    def on_clock(self, data: bytes):
        sec, nanosec = struct.unpack_from("<iI", data, 4)
        self.sim_time = sec + 1e-9 * nanosec


def bag_latency(bag: str) -> np.ndarray:
    """Command publish time minus state publish time [s], per answered state, from a bag."""
    from controller_pkg.recording import BagReader

    state, cmd = {}, {}
    for m in BagReader(Path(bag)).messages(["/joint_states", "/joint_commands"]):
        (state if m.topic == "/joint_states" else cmd).setdefault(m.data[4:12],
                                                                  m.publish_time_ns)
    return np.array([1e-9 * (cmd[k] - t) for k, t in state.items() if k in cmd])


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a running process [s] (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run_once(seconds: float, folder: str, recorder: bool = False, viewer: bool = True,
             priority: int = 0) -> dict:
    params = os.path.join(folder, "sim.yaml")
    with open(params, "w") as f:
        yaml.safe_dump({"sim_bridge": {"ros__parameters": {"mode": "lockstep"}}}, f)
    bag = os.path.join(folder, f"bag_{time.monotonic_ns()}")
    off = [] if viewer else ["-p", "tf.rate:=0.0", "-p", "markers.rate:=0.0"]
    procs, names = [], []
    if recorder:
        rec = os.path.join(folder, "rec.yaml")
        with open(rec, "w") as f:
            yaml.safe_dump({"mcap_recorder": {"ros__parameters": {
                "output": bag, "stats_period": 0.0,
                "expected_topics": ["/joint_commands:sensor_msgs/msg/JointState"]}}}, f)
        procs.append(subprocess.Popen(
            [shutil.which("mcap_recorder"), "--ros-args", "--params-file", rec],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        names.append("recorder")
    names += ["sim", "controller"]
    procs += [
        subprocess.Popen([shutil.which("sim_bridge"), "--ros-args", "--params-file", params,
                          *off[:2]], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
        subprocess.Popen([shutil.which("qp_controller"), "--ros-args", *off],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
    ]
    for p in procs[-2:] if priority else ():  # sim_bridge and qp_controller
        refused = make_realtime(p.pid, priority)
        if refused:
            print(f"{refused}: normal priority")
    node = Observer(latency=not recorder)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 60.0
        while node.sim_time < 1.5 and time.monotonic() < deadline:  # started and running
            ex.spin_once(timeout_sec=0.05)
        t0_wall, t0_sim = time.perf_counter(), node.sim_time
        cpu0 = [cpu_seconds(p.pid) for p in procs]
        while node.sim_time < t0_sim + seconds and time.monotonic() < deadline + 20 * seconds:
            ex.spin_once(timeout_sec=0.05)
        wall, sim = time.perf_counter() - t0_wall, node.sim_time - t0_sim
        cycles = max(sim / 0.005, 1.0)
        cpu = {n: (cpu_seconds(p.pid) - c) / cycles for n, p, c in zip(names, procs, cpu0,
                                                                       strict=True)}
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
    if recorder:
        lat = bag_latency(bag)
    else:
        lat = np.array([node.cmd_t[k] - t for k, t in node.state_t.items() if k in node.cmd_t])
    return {"rtf": sim / wall, "latency": lat, "cpu": cpu}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=10.0, help="sim seconds per run")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--recorder", action="store_true",
                        help="also run mcap_recorder; latency from the bag's publish times")
    parser.add_argument("--no-viewer-topics", action="store_true",
                        help="tf.rate and markers.rate 0 (no /tf, no /controller/markers)")
    parser.add_argument("--rt-priority", type=int, default=0, metavar="N",
                        help="run sim_bridge and qp_controller under SCHED_FIFO N (as "
                        "run_scenario does in real time): the loop's speed without the "
                        "machine's other load; 0: normal scheduling. Not with --recorder: a "
                        "lockstep loop under SCHED_FIFO never sleeps and starves it")
    args = parser.parse_args()
    if args.rt_priority and args.recorder:
        parser.error("--rt-priority with --recorder: the loop would starve the recorder")
    rclpy.init()
    rtfs, lats, cpus = [], [], []
    with tempfile.TemporaryDirectory() as folder:
        for i in range(args.runs):
            r = run_once(args.seconds, folder, args.recorder, not args.no_viewer_topics,
                         args.rt_priority)
            rtfs.append(r["rtf"])
            lats.append(r["latency"])
            cpus.append(r["cpu"])
            print(f"run {i}: real-time factor {r['rtf']:.2f}x, latency median "
                  f"{1e3 * np.median(r['latency']):.2f} ms, p99 "
                  f"{1e3 * np.percentile(r['latency'], 99):.2f} ms "
                  f"({r['latency'].size} states); CPU per cycle "
                  + ", ".join(f"{n} {1e6 * c:.0f} us" for n, c in r["cpu"].items()))
    allat = np.concatenate(lats)
    if args.rt_priority:
        print("(under --rt-priority the observer, at normal priority, reads states and commands "
              "late and together: its latency figures mean nothing)")
    what = "3 processes with the recorder, latency from the bag" if args.recorder else \
        "2 processes, latency seen by an observer"
    print(f"closed loop over DDS ({what}, lockstep): real-time factor median "
          f"{np.median(rtfs):.2f}x (target >= {3 if args.recorder else 5}); state-to-command "
          f"latency median {1e3 * np.median(allat):.2f} ms, p99 "
          f"{1e3 * np.percentile(allat, 99):.2f} ms (target p99 <= 1 ms); CPU per cycle "
          "(user + system, median of runs; less load-dependent than wall time) "
          + ", ".join(f"{n} {1e6 * np.median([c[n] for c in cpus]):.0f} us" for n in cpus[0]))
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
