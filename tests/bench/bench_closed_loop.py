"""Benchmark: the closed loop over DDS, sim_bridge and qp_controller as separate processes.

Prints the lockstep real-time factor (sim seconds per wall second, from the simulator's own
/diagnostics at 10 Hz: the observer is on none of the loop's topics), the CPU time (user +
system) each process spends per control cycle (the machine's load moves it much less than wall
time) and, with ``--recorder``, the state-to-command latency from the bag (publish time of the
command answering state k minus publish time of state k, both stamped by DDS at the writers: no
observer in the path), median and p99, and the cycle's wall-time budget (:func:`cycle_budget`).
``--observer-latency`` (without the recorder) has the observer time states and commands as it
receives them instead, a third process on the loop's topics. Targets (issue 10): real-time
factor >= 5 (2 processes), >= 3 with the recorder; latency p99 <= 1 ms.

    python tests/bench/bench_closed_loop.py [--seconds 10] [--runs 3] [--recorder]
        [--observer-latency]   # without --recorder: latency as a third process sees it
        [--no-viewer-topics]   # /tf and /controller/markers off, to see what they cost
        [--rt-priority 50]     # sim_bridge and qp_controller under SCHED_FIFO
        [--cpus auto|none|S,C] # their CPUs, as run_scenario pins them (default auto)
        [--vs-unpinned]        # each run also unpinned, interleaved: the ratio pair by pair
"""

import argparse
import os
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from controller_pkg.ros.process_priority import loop_cpus, make_realtime, pin
from controller_pkg.ros.scenario_runner import parse_cpus


class Observer(Node):
    """The sim time from the simulator's /diagnostics (10 Hz: nothing on the loop's topics).

    With ``latency``, also the receive times of states and commands by stamp (raw, no
    decoding): a third process on the loop's topics, whose wake-ups load the loop.
    """

    def __init__(self, latency: bool = False):
        super().__init__("bench_observer")
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.state_t, self.cmd_t = {}, {}
        self.sim_time = 0.0
        if latency:
            self.create_subscription(JointState, "/joint_states", self.on_state, qos, raw=True)
            self.create_subscription(JointState, "/joint_commands", self.on_cmd, qos, raw=True)
        self.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 10)

    def on_state(self, data: bytes):
        self.state_t.setdefault(data[4:12], time.perf_counter())

    def on_cmd(self, data: bytes):
        self.cmd_t.setdefault(data[4:12], time.perf_counter())

    def on_diagnostics(self, msg: DiagnosticArray):
        for status in msg.status:
            if status.name.startswith("sim_bridge"):
                values = {kv.key: kv.value for kv in status.values}
                self.sim_time = float(values.get("sim_time", self.sim_time))


#: Topics of the cycle budget, all stamped with the state's stamp (bytes 4:12 of the CDR).
BUDGET_TOPICS = ("/joint_states", "/imu", "/joint_commands", "/controller/status",
                 "/sim/ground_truth/joints")


def bag_timeline(bag: str) -> dict[str, dict[bytes, int]]:
    """First publish time [ns] of each stamp on each budget topic (DDS source timestamps)."""
    from controller_pkg.recording import BagReader

    first = {t: {} for t in BUDGET_TOPICS}
    for m in BagReader(Path(bag)).messages(list(BUDGET_TOPICS)):
        first[m.topic].setdefault(m.data[4:12], m.publish_time_ns)
    return first


def bag_latency(timeline: dict) -> np.ndarray:
    """Command publish time minus state publish time [s], per answered state."""
    state, cmd = timeline["/joint_states"], timeline["/joint_commands"]
    return np.array([1e-9 * (cmd[k] - t) for k, t in state.items() if k in cmd])


def cycle_budget(timeline: dict) -> dict[str, float]:
    """Median wall time of each leg of the lockstep cycle [s], from the publish times.

    state -> imu: the simulator's second publication; imu -> command: the controller's cycle
    (receive, step, command); command -> next state: the simulator's (receive, guard, physics,
    read-out); command -> status: the controller's extras after the command (constraints,
    estimated base, viewer topics, status), which overlap the simulator's leg.
    """
    js = timeline["/joint_states"]
    keys = sorted(js, key=js.get)

    def leg(a: str, b: str, shift: int = 0) -> float:
        ta, tb = timeline[a], timeline[b]
        pairs = [(ta.get(k), tb.get(n)) for k, n in zip(keys, keys[shift:], strict=False)]
        d = [y - x for x, y in pairs if x is not None and y is not None]
        return 1e-9 * float(np.median(d)) if d else float("nan")

    return {"cycle": leg("/joint_states", "/joint_states", 1),
            "state -> imu": leg("/joint_states", "/imu"),
            "imu -> command": leg("/imu", "/joint_commands"),
            "command -> next state": leg("/joint_commands", "/joint_states", 1),
            "command -> status": leg("/joint_commands", "/controller/status"),
            "state -> ground truth": leg("/joint_states", "/sim/ground_truth/joints")}


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a running process [s] (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


#: Period of the simulator's /diagnostics, where the bench reads the sim time [s].
DIAGNOSTICS_PERIOD = 0.1


def run_once(seconds: float, folder: str, recorder: bool = False, viewer: bool = True,
             priority: int = 0, observer_latency: bool = False, cpus=None) -> dict:
    params = os.path.join(folder, "sim.yaml")
    with open(params, "w") as f:
        yaml.safe_dump({"sim_bridge": {"ros__parameters": {
            "mode": "lockstep", "diagnostics.period": DIAGNOSTICS_PERIOD}}}, f)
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
    for p, cpu in zip(procs[-2:], cpus or (), strict=False):  # spawned: threads inherit it
        refused = pin(p.pid, cpu)
        if refused:
            print(f"{refused}: not pinned")
    for p in procs[-2:] if priority else ():  # sim_bridge and qp_controller
        refused = make_realtime(p.pid, priority)
        if refused:
            print(f"{refused}: normal priority")
    node = Observer(latency=observer_latency)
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
        ex.shutdown()
    budget = {}
    if recorder:
        timeline = bag_timeline(bag)
        lat, budget = bag_latency(timeline), cycle_budget(timeline)
    elif observer_latency:
        lat = np.array([node.cmd_t[k] - t for k, t in node.state_t.items() if k in node.cmd_t])
    else:
        lat = np.array([np.nan])
    return {"rtf": sim / wall, "latency": lat, "cpu": cpu, "budget": budget}


def _latency(lat: np.ndarray) -> str:
    if not np.isfinite(lat).any():
        return "latency not measured (--recorder: from the bag)"
    return (f"latency median {1e3 * np.median(lat):.2f} ms, p99 "
            f"{1e3 * np.percentile(lat, 99):.2f} ms ({lat.size} states)")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=10.0, help="sim seconds per run")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--recorder", action="store_true",
                        help="also run mcap_recorder; latency from the bag's publish times")
    parser.add_argument("--observer-latency", action="store_true",
                        help="without --recorder: latency as seen by the observer, which then "
                        "subscribes to /joint_states and /joint_commands (a third process on the "
                        "loop's topics: it slows the loop)")
    parser.add_argument("--no-viewer-topics", action="store_true",
                        help="tf.rate and markers.rate 0 (no /tf, no /controller/markers)")
    parser.add_argument("--rt-priority", type=int, default=0, metavar="N",
                        help="run sim_bridge and qp_controller under SCHED_FIFO N (as "
                        "run_scenario does in real time): the loop's speed without the "
                        "machine's other load; 0: normal scheduling. Not with --recorder: a "
                        "lockstep loop under SCHED_FIFO never sleeps and starves it")
    parser.add_argument("--cpus", default="auto", metavar="SIM,CONTROLLER",
                        help="CPUs of sim_bridge and qp_controller, as run_scenario pins them "
                        "(auto: the first two this process may use; none: not pinned)")
    parser.add_argument("--vs-unpinned", action="store_true",
                        help="each run pinned, then unpinned: both medians and the pair ratios")
    args = parser.parse_args()
    try:
        cpus = parse_cpus(args.cpus)
    except ValueError as exc:
        parser.error(f"--cpus {args.cpus}: {exc}")
    cpus = loop_cpus() if cpus == "auto" else cpus
    if args.rt_priority and args.recorder:
        parser.error("--rt-priority with --recorder: the loop would starve the recorder")
    rclpy.init()
    rtfs, lats, cpus_used, budgets, unpinned = [], [], [], [], []
    with tempfile.TemporaryDirectory() as folder:
        for i in range(args.runs):
            if args.vs_unpinned:
                u = run_once(args.seconds, folder, args.recorder, not args.no_viewer_topics,
                             args.rt_priority, args.observer_latency and not args.recorder)
                unpinned.append(u["rtf"])
            r = run_once(args.seconds, folder, args.recorder, not args.no_viewer_topics,
                         args.rt_priority, args.observer_latency and not args.recorder, cpus)
            rtfs.append(r["rtf"])
            lats.append(r["latency"])
            cpus_used.append(r["cpu"])
            budgets.append(r["budget"])
            print(f"run {i}: real-time factor {r['rtf']:.2f}x, {_latency(r['latency'])}; "
                  "CPU per cycle "
                  + ", ".join(f"{n} {1e6 * c:.0f} us" for n, c in r["cpu"].items()))
    allat = np.concatenate(lats)
    if args.rt_priority and args.observer_latency:
        print("(under --rt-priority the observer, at normal priority, reads states and commands "
              "late and together: its latency figures mean nothing)")
    what = "3 processes with the recorder, latency from the bag" if args.recorder else \
        "2 processes and an observer on their topics" if args.observer_latency else \
        "2 processes, no latency without --recorder"
    print(f"closed loop over DDS ({what}, lockstep): real-time factor median "
          f"{np.median(rtfs):.2f}x (target >= {3 if args.recorder else 5}); state-to-command "
          f"{_latency(allat)} (target p99 <= 1 ms); CPU per cycle "
          "(user + system, median of runs; less load-dependent than wall time) "
          + ", ".join(f"{n} {1e6 * np.median([c[n] for c in cpus_used]):.0f} us"
                      for n in cpus_used[0]) + f"; sim, controller on CPUs {cpus or 'any'}")
    if unpinned:
        print(f"unpinned, interleaved: real-time factor median {np.median(unpinned):.2f}x; "
              "pinned / unpinned pair by pair "
              + ", ".join(f"{a / b:.2f}" for a, b in zip(rtfs, unpinned, strict=True)))
    if args.recorder:
        print("cycle budget from the bag (publish times, median of runs' medians): " + ", ".join(
            f"{leg} {1e3 * np.median([b[leg] for b in budgets]):.2f} ms" for leg in budgets[0]))
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
