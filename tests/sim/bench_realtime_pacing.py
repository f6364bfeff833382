"""Benchmark: sim_bridge's realtime pacing against the wall clock (prints figures, asserts none).

A fake controller echoes every new state's stamp in a command holding the first measured posture,
after ``--work`` ms of busy Python work per state (a controller step; ``--spike-every`` /
``--spike-ms`` add an occasional long cycle). sim_bridge runs either in a child process (its
console script's module, ``--setup process``, as ``run_scenario`` starts it) or in this process
on the echo's executor (``--setup in-process``, as ``run_scenario --in-process`` and the tests do,
where the echo's callbacks hold the GIL and the executor). Runs of the pacing modes are
interleaved; each run measures, over ``--duration`` wall seconds:

- ratio: sim seconds advanced / wall seconds elapsed, from the stamps and receipt times of the
  states the echo received (1.00 is the target);
- from the sim's ``/diagnostics`` (when it publishes them): overruns, resyncs, late commands,
  missed deadlines and the sim's own pacing ratio;
- the machine load (``/proc/loadavg``) at the start and end of the run.

    source ros_ws/env.sh
    python tests/sim/bench_realtime_pacing.py [--runs 3] [--duration 20] [--work 1.0]
        [--pacing thread executor timer] [--setup process] [--old-sim DIR] [-p name:=value]

``--pacing timer`` runs a sim_bridge that has no ``realtime.pacing`` parameter: with
``--old-sim DIR`` (DIR holding a copy of the older ``sim_bridge`` package, put first on the
child's PYTHONPATH) it measures the old pacing, a ROS timer on the executor, side by side.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from controller_pkg.ros.executors import make_executor


def _load() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


class Echo:
    """The fake controller: answers each new state once, after busy work."""

    def __init__(self, context, work_ms: float, spike_every: int, spike_ms: float):
        self.node = rclpy.create_node("bench_echo", context=context)
        self.pub = self.node.create_publisher(JointState, "joint_commands", 10)
        self.node.create_subscription(JointState, "joint_states", self._on_state, 10)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self.command = JointState()
        self.samples: list[tuple[float, int]] = []  # (receipt wall time, stamp ns)
        self.diagnostics: dict[str, str] = {}
        self.work, self.spike_every, self.spike = work_ms * 1e-3, spike_every, spike_ms * 1e-3
        self._last = None

    def _on_state(self, msg: JointState) -> None:
        now = time.monotonic()
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if stamp == self._last:
            return  # a re-published state
        self._last = stamp
        self.samples.append((now, stamp))
        if not self.command.name:
            self.command.name = list(msg.name)
            self.command.position = msg.position
        busy = self.work
        if self.spike_every and len(self.samples) % self.spike_every == 0:
            busy = self.spike
        end = time.perf_counter() + busy
        while time.perf_counter() < end:  # Python work: holds the GIL, as a controller step
            pass
        self.command.header.stamp = msg.header.stamp
        self.pub.publish(self.command)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.startswith("sim_bridge"):
                self.diagnostics = {kv.key: kv.value for kv in status.values}


def _spin_for(executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)


def _figures(echo: Echo, first: int, diag0: dict) -> dict:
    (w0, s0), (w1, s1) = echo.samples[first], echo.samples[-1]
    gaps = [b[0] - a[0] for a, b in zip(echo.samples[first:], echo.samples[first + 1:],
                                        strict=False)]
    out = {"ratio": (s1 - s0) * 1e-9 / (w1 - w0), "wall_s": w1 - w0,
           "states": len(echo.samples) - first,
           "gap_p99_ms": 1e3 * statistics.quantiles(gaps, n=100)[98] if len(gaps) > 100 else 0}
    d = echo.diagnostics
    for key in ("overruns", "resyncs", "late_commands", "missed_deadlines"):
        if key in d:
            out[key] = int(d[key]) - int(diag0.get(key, 0))
    if "pacing_ratio_total" in d:
        out["sim_ratio"] = float(d["pacing_ratio_total"])
    return out


def _run(args, pacing: str) -> dict:
    params = ["mode:=realtime"] + list(args.param)
    if pacing != "timer":
        params.append(f"realtime.pacing:={pacing}")
    context = rclpy.context.Context()
    rclpy.init(context=context)
    child, sim, log = None, None, None
    echo = Echo(context, args.work, args.spike_every, args.spike_ms)
    try:
        if args.setup == "process":
            env = os.environ.copy()
            if pacing == "timer" and args.old_sim:
                env["PYTHONPATH"] = f"{args.old_sim}:{env.get('PYTHONPATH', '')}"
            cmd = [sys.executable, "-m", "sim_bridge.sim_bridge_node", "--ros-args",
                   "--log-level", "warn"]
            for p in params:
                cmd += ["-p", p]
            log = tempfile.NamedTemporaryFile("w+", prefix="sim_bridge_", suffix=".log",
                                              delete=False)
            child = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
            executor = make_executor("events", context)
        else:
            from sim_bridge.sim_bridge_node import SimBridgeNode

            overrides = []
            for p in params:
                name, value = p.split(":=")
                overrides.append(Parameter(name, value=value))
            sim = SimBridgeNode(context=context, parameter_overrides=overrides)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(sim)
        executor.add_node(echo.node)
        start = time.monotonic()
        while not echo.samples and time.monotonic() - start < 60:
            if child is not None and child.poll() is not None:
                raise RuntimeError(f"sim_bridge exited with {child.returncode}")
            executor.spin_once(timeout_sec=0.1)
        if not echo.samples:
            raise RuntimeError("sim_bridge published no state")
        _spin_for(executor, 2.0)  # warm-up, and a first /diagnostics
        diag0, first, load0 = dict(echo.diagnostics), len(echo.samples) - 1, _load()
        _spin_for(executor, args.duration)
        _spin_for(executor, 1.1)  # the /diagnostics covering the run's end
        out = _figures(echo, first, diag0)
        out["load"] = f"{load0} -> {_load()}"
        return out
    finally:
        executor.remove_node(echo.node)
        echo.node.destroy_node()
        if sim is not None:
            executor.remove_node(sim)
            sim.destroy_node()
        if child is not None:
            child.terminate()
            try:
                child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                child.kill()
            text = Path(log.name).read_text()
            log.close()
            if "Traceback" in text or child.returncode not in (0, -15):
                print(f"sim_bridge exited with {child.returncode}; its log {log.name}:\n"
                      + text[-3000:])
            else:
                Path(log.name).unlink()
        context.try_shutdown()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--duration", type=float, default=20.0, help="wall seconds per run")
    parser.add_argument("--work", type=float, default=1.0, help="echo work per state [ms]")
    parser.add_argument("--spike-every", type=int, default=0, help="a long cycle every N states")
    parser.add_argument("--spike-ms", type=float, default=20.0, help="length of a long cycle")
    parser.add_argument("--pacing", nargs="+", default=["thread", "executor"],
                        help="realtime.pacing values to interleave ('timer': set none)")
    parser.add_argument("--setup", choices=("process", "in-process"), default="process")
    parser.add_argument("--old-sim", default="",
                        help="folder with an older sim_bridge package, for --pacing timer")
    parser.add_argument("--switch-interval", type=float, default=0.0,
                        help="in-process: sys.setswitchinterval for this process [s] (0: keep)")
    parser.add_argument("-p", "--param", action="append", default=[],
                        help="sim_bridge parameter override, name:=value")
    args = parser.parse_args()
    if args.switch_interval > 0:
        sys.setswitchinterval(args.switch_interval)
    print(f"setup {args.setup}, echo work {args.work} ms"
          + (f", {args.spike_ms} ms every {args.spike_every} states" if args.spike_every else "")
          + f", {args.duration:g} s per run, {os.cpu_count()} cores, GIL switch interval "
          f"{sys.getswitchinterval() * 1e3:g} ms, load {_load()}")
    results: dict[str, list[dict]] = {p: [] for p in args.pacing}
    for run in range(args.runs):
        for pacing in args.pacing:
            r = _run(args, pacing)
            results[pacing].append(r)
            extra = " ".join(f"{k} {v}" for k, v in r.items()
                             if k not in ("ratio", "wall_s", "states", "load"))
            print(f"run {run + 1} {pacing:>8}: ratio {r['ratio']:.4f} over {r['wall_s']:.1f} s "
                  f"({r['states']} states) {extra}; load {r['load']}", flush=True)
    for pacing, rs in results.items():
        ratios = [r["ratio"] for r in rs]
        summary = f"{pacing:>8}: median ratio {statistics.median(ratios):.4f} " \
                  f"(min {min(ratios):.4f}, max {max(ratios):.4f})"
        for key in ("overruns", "resyncs", "late_commands", "missed_deadlines"):
            if key in rs[0]:
                summary += f", {key} {[r[key] for r in rs]}"
        print(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
