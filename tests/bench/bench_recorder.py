"""Benchmark of the recorder: throughput with zero drops against a publisher process over DDS.

Run: ``source ros_ws/env.sh && python tests/bench/bench_recorder.py [--rates 200 1000 2000]``.
Prints, per publisher rate (ticks/s of 8 controller-like topics), the messages/s and MB/s the
recorder wrote, received vs written vs sent, and the recorder's CPU time per message; then the
cost of the write path alone (BagWriter.write) per message, median of repeats.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PUBLISHER = ROOT / "tests" / "recording" / "stream_publisher.py"


def write_path_cost(repeats: int = 5, n: int = 20_000) -> tuple[float, float]:
    """Median cost [us] of BagWriter.write per message (JointState of 32 joints), and of
    mcap_ros2's Python encoder per message for comparison."""
    from mcap_ros2._dynamic import serialize_dynamic
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from controller_pkg.recording import BagWriter, MessageDefinitionSource

    definition = MessageDefinitionSource().get("sensor_msgs/msg/JointState")
    names = [f"joint_{i}" for i in range(32)]
    data = serialize_message(JointState(name=names, position=[0.1] * 32, velocity=[0.0] * 32,
                                        effort=[0.0] * 32))
    costs = []
    for r in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            writer = BagWriter(Path(tmp) / f"b{r}")
            channel = writer.add_topic("/joint_states", definition)
            t0 = time.perf_counter()
            for k in range(n):
                writer.write(channel, k, data)
            costs.append((time.perf_counter() - t0) / n * 1e6)
            writer.close()
    encode = serialize_dynamic("sensor_msgs/msg/JointState", definition.text)[
        "sensor_msgs/msg/JointState"]
    msg = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "name": names,
           "position": [0.1] * 32, "velocity": [0.0] * 32, "effort": [0.0] * 32}
    enc = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(2000):
            encode(msg)
        enc.append((time.perf_counter() - t0) / 2000 * 1e6)
    return statistics.median(costs), statistics.median(enc)


def run_rate(rate: float, seconds: float) -> dict:
    """Record the 8-topic stream published at ``rate`` ticks/s for ``seconds`` [s]."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from controller_pkg.ros.mcap_recorder import McapRecorder, drain

    ticks = int(rate * seconds)
    context = Context()
    rclpy.init(context=context)
    with tempfile.TemporaryDirectory() as tmp:
        recorder = McapRecorder(context=context, parameter_overrides=[
            Parameter("output", value=str(Path(tmp) / "bag")),
            Parameter("topic_regex", value="^/stream/"),
            Parameter("discovery_period", value=0.1), Parameter("stats_period", value=0.0)])
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(recorder)
        proc = subprocess.Popen([sys.executable, str(PUBLISHER), str(rate), str(ticks)],
                                env=os.environ.copy(), stdout=subprocess.PIPE, text=True)
        cpu0 = None
        while proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
            if cpu0 is None and recorder.received:
                cpu0, n0 = time.process_time(), recorder.received
        drain(executor, recorder)
        cpu = time.process_time() - (cpu0 or 0.0)
        report = json.loads(proc.stdout.read().strip().splitlines()[-1])
        recorder.close()
        s = recorder.stats()
        size = (Path(tmp) / "bag" / "bag_0.mcap").stat().st_size
        executor.remove_node(recorder)
        recorder.destroy_node()
        executor.shutdown()
    context.try_shutdown()
    elapsed = report["elapsed"]
    return {
        "rate": rate, "sent": report["sent"], "received": s.received, "written": s.written,
        "lost": s.lost, "dropped": report["sent"] - s.written,
        "msgs_per_s": s.written / elapsed, "MB_per_s": size / elapsed / 1e6,
        "cpu_us_per_msg": cpu / max(s.received - (n0 if cpu0 else 0), 1) * 1e6,
    }


def main():
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--rates", type=float, nargs="+", default=[200.0, 500.0, 1000.0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    write_us, encode_us = write_path_cost()
    print(f"write path (BagWriter.write, JointState 32 joints): {write_us:.1f} us/msg median; "
          f"mcap_ros2 Python encoder alone: {encode_us:.1f} us/msg")
    print("rate[Hz] topics  sent  written  dropped(med/max)  lost  msgs/s   MB/s  "
          "recorder_cpu[us/msg]")
    for rate in args.rates:
        runs = [run_rate(rate, args.seconds) for _ in range(args.repeats)]
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        print(f"{rate:8.0f} {8:6d} {med['sent']:5.0f} {med['written']:8.0f} "
              f"{med['dropped']:8.0f}/{max(r['dropped'] for r in runs):<8d} "
              f"{max(r['lost'] for r in runs):5d} "
              f"{med['msgs_per_s']:7.0f} {med['MB_per_s']:6.2f} {med['cpu_us_per_msg']:8.1f}")


if __name__ == "__main__":
    main()
