"""Benchmark of the recorder process: zero drops and its CPU cost per message, idle and loaded.

Run: ``source ros_ws/env.sh && python tests/bench/bench_recorder.py [--rates 200 1000]
[--loads 0 2] [--executors events single_threaded] [--repeats 3] [--seconds 5]``.

For each load (number of ``while True: pass`` busy loops started before, killed after), executor
and publisher rate (ticks/s of the 8 controller-like topics of ``stream_publisher.py``), the
``mcap_recorder`` console script records the stream from another process, subscribed up front
(``expected_topics``). Printed: sent / received / written per topic (received from the bag's
custom_data, written from metadata.yaml, sent by the publisher), dropped and lost, and the
recorder's CPU per message: the CPU time of all its threads (``/proc/PID/task/*/schedstat``,
[ns]) from the publisher's first message to 0.2 s after its last, over the messages sent, and
of its main thread alone (executor and write path; the rest is Fast DDS's reception threads);
medians of the repeats (configurations interleaved: A B A B ...), the load average beside
them; per topic, the run with the most drops.
First, the in-process costs of the write path alone (``BagWriter.write``) and of the
subscription callback (``TopicRecorder``).
"""

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
PUBLISHER = ROOT / "tests" / "recording" / "stream_publisher.py"
sys.path.insert(0, str(PUBLISHER.parent))
BUSY_LOOP = "while True: pass"


def stream_topics() -> list[tuple[str, str]]:
    """(topic, pkg/msg/Type) of the stream."""
    from stream_publisher import messages

    return [(topic, f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}")
            for topic, cls, _ in messages("/stream")]


def cpu_ns(pid: int) -> tuple[int, int]:
    """CPU time of every live thread of a process, and of its main thread alone [ns]."""
    total = main = 0
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            ns = int((task / "schedstat").read_text().split()[0])
        except (OSError, ValueError, IndexError):
            continue  # the thread ended meanwhile
        total += ns
        if task.name == str(pid):
            main = ns
    return total, main


def in_process_costs(repeats: int = 5, n: int = 20_000) -> dict[str, float]:
    """Median costs [us] per message: BagWriter.write, the TopicRecorder callback (both
    calling conventions), and mcap_ros2's Python encoder for comparison."""
    from mcap_ros2._dynamic import serialize_dynamic
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from controller_pkg.recording import BagWriter, MessageDefinitionSource, TopicRecorder

    definition = MessageDefinitionSource().get("sensor_msgs/msg/JointState")
    names = [f"joint_{i}" for i in range(32)]
    data = serialize_message(JointState(name=names, position=[0.1] * 32, velocity=[0.0] * 32,
                                        effort=[0.0] * 32))
    info = {"source_timestamp": 1, "received_timestamp": 2, "publication_sequence_number": 1,
            "reception_sequence_number": None}
    costs: dict[str, list[float]] = {"write": [], "callback_pair": [], "callback_two": []}
    for r in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            writer = BagWriter(Path(tmp) / f"b{r}")
            channel = writer.add_topic("/joint_states", definition)
            t0 = time.perf_counter()
            for k in range(n):
                writer.write(channel, k, data, k)
            costs["write"].append((time.perf_counter() - t0) / n * 1e6)
            recorder = TopicRecorder(writer, channel=channel)
            pair = (data, info)
            t0 = time.perf_counter()
            for _ in range(n):
                recorder(pair)
            costs["callback_pair"].append((time.perf_counter() - t0) / n * 1e6)
            t0 = time.perf_counter()
            for _ in range(n):
                recorder(data, info)
            costs["callback_two"].append((time.perf_counter() - t0) / n * 1e6)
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
    out = {k: statistics.median(v) for k, v in costs.items()}
    out["mcap_ros2_encode"] = statistics.median(enc)
    return out


def recorder_command(params_file: Path) -> list[str]:
    """The recorder's console script (or its module) with a params file."""
    exe = shutil.which("mcap_recorder")
    head = [exe] if exe else [sys.executable, "-m", "controller_pkg.ros.mcap_recorder"]
    return [*head, "--ros-args", "--params-file", str(params_file)]


def run_once(rate: float, seconds: float, executor: str, tmp: Path, tag: str,
             spin_period: float | None = None, publisher_depth: int = 100) -> dict:
    """Record the stream at ``rate`` ticks/s for ``seconds`` [s] with a recorder process."""
    topics = stream_topics()
    bag = tmp / f"bag_{tag}"
    params = tmp / f"recorder_{tag}.yaml"
    ros_params = {
        "output": str(bag), "topic_regex": "^/stream/", "discovery_period": 0.1,
        "stats_period": 0.0, "executor": executor,
        "expected_topics": [f"{t}:{ty}" for t, ty in topics]}
    if spin_period is not None:
        ros_params["spin_period"] = spin_period
    params.write_text(yaml.safe_dump({"mcap_recorder": {"ros__parameters": ros_params}}))
    log = (tmp / f"recorder_{tag}.log").open("w")
    recorder = subprocess.Popen(recorder_command(params), stdout=log, stderr=subprocess.STDOUT,
                                env=os.environ.copy())
    ticks = int(rate * seconds)
    publisher = subprocess.Popen([sys.executable, str(PUBLISHER), str(rate), str(ticks),
                                  "/stream", str(publisher_depth)],
                                 env=os.environ.copy(), stdout=subprocess.PIPE, text=True)
    try:
        cpu0 = cpu1 = None
        report = None
        for line in publisher.stdout:
            event = json.loads(line)
            if event.get("start"):
                cpu0 = cpu_ns(recorder.pid)
            elif "sent" in event:
                report = event
                time.sleep(0.2)  # the recorder takes what is still queued
                cpu1 = cpu_ns(recorder.pid)
        publisher.wait(timeout=30)
        recorder.send_signal(signal.SIGINT)
        rc = recorder.wait(timeout=30)
    finally:
        for proc in (publisher, recorder):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        log.close()
    if report is None or cpu0 is None or rc != 0:
        raise RuntimeError(f"run {tag} failed (recorder exit {rc}); see "
                           f"{tmp / f'recorder_{tag}.log'}:\n"
                           f"{(tmp / f'recorder_{tag}.log').read_text()[-2000:]}")
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    custom = info.get("custom_data") or {}
    written = {t["topic_metadata"]["name"]: t["message_count"]
               for t in info["topics_with_message_count"]}
    received = json.loads(custom.get("recorder_received_by_topic", "{}"))
    per_topic_sent = report["sent"] // len(report["topics"])
    rows = {t: (per_topic_sent, received.get(t, 0), written.get(t, 0)) for t, _ in topics}
    total_written = sum(w for _, _, w in rows.values())
    return {
        "rows": rows, "sent": report["sent"], "written": total_written,
        "dropped": report["sent"] - total_written, "lost": int(custom.get("recorder_lost", 0)),
        "cpu_us_per_msg": (cpu1[0] - cpu0[0]) / 1e3 / report["sent"],
        "main_us_per_msg": (cpu1[1] - cpu0[1]) / 1e3 / report["sent"],
        "elapsed": report["elapsed"],
    }


def start_load(n: int) -> list[subprocess.Popen]:
    """``n`` busy loops (one core each)."""
    return [subprocess.Popen([sys.executable, "-c", BUSY_LOOP]) for _ in range(n)]


def stop_load(procs: list[subprocess.Popen]):
    """Kill the busy loops this benchmark started."""
    for proc in procs:
        proc.kill()
    for proc in procs:
        proc.wait()


def main():
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--rates", type=float, nargs="+", default=[200.0, 1000.0])
    parser.add_argument("--loads", type=int, nargs="+", default=[0, 2],
                        help="busy loops running during the runs")
    parser.add_argument("--executors", nargs="+", default=["events", "single_threaded"])
    parser.add_argument("--spin-periods", type=float, nargs="+", default=[None],
                        help="the recorder's spin_period values [s] (default: its default)")
    parser.add_argument("--publisher-depth", type=int, default=100,
                        help="the publisher's history depth (sim_bridge and qp_controller: 10)")
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--per-topic", action="store_true",
                        help="a row per topic for every run (default: the worst run only)")
    args = parser.parse_args()
    costs = in_process_costs()
    print(f"in process, JointState of 32 joints [us/msg, median]: BagWriter.write "
          f"{costs['write']:.1f}; TopicRecorder callback {costs['callback_pair']:.1f} "
          f"(EventsExecutor's (data, info) pair), {costs['callback_two']:.1f} (data, info); "
          f"mcap_ros2 Python encoder alone {costs['mcap_ros2_encode']:.1f}")
    print("load executor/spin_period rate[Hz]  sent/run  written(med)  dropped(med/max)  lost  "
          "recorder_cpu[us/msg] med (min-max)  main_thread[us/msg] med  loadavg(1 min, med)")
    configs = [(e, p, rate) for e in args.executors for p in args.spin_periods
               for rate in args.rates]
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        for load in args.loads:
            busy = start_load(load)
            try:
                time.sleep(0.5 if load else 0.0)
                runs: dict[tuple, list[dict]] = {c: [] for c in configs}
                for r in range(args.repeats):  # interleaved: A B A B ...
                    for executor, period, rate in configs:
                        tag = f"{load}_{executor}_{period}_{rate:g}_{r}"
                        run = run_once(rate, args.seconds, executor, tmp, tag, period,
                                       args.publisher_depth)
                        run["loadavg"] = os.getloadavg()[0]
                        runs[executor, period, rate].append(run)
                        if args.per_topic:
                            for topic, (s, rc, w) in run["rows"].items():
                                print(f"    {tag} {topic:28s} sent {s:6d} received {rc:6d} "
                                      f"written {w:6d}")
                for (executor, period, rate), done in runs.items():
                    report(load, executor, period, rate, done)
            finally:
                stop_load(busy)


def report(load: int, executor: str, period: float | None, rate: float, runs: list[dict]):
    """Print the medians of one configuration, then its worst run per topic."""
    label = executor if period is None else f"{executor}/{period:g}"
    cpu = [r["cpu_us_per_msg"] for r in runs]
    dropped = [r["dropped"] for r in runs]
    print(f"{load:4d} {label:22s} {rate:8.0f} {runs[0]['sent']:9d} "
          f"{statistics.median(r['written'] for r in runs):12.0f} "
          f"{statistics.median(dropped):8.0f}/{max(dropped):<8d} "
          f"{max(r['lost'] for r in runs):5d}  "
          f"{statistics.median(cpu):10.1f} ({min(cpu):.1f}-{max(cpu):.1f})"
          f"{statistics.median(r['main_us_per_msg'] for r in runs):14.1f}"
          f"{'':12s}{statistics.median(r['loadavg'] for r in runs):.2f}", flush=True)
    # per topic, the run with the most drops (the first when none)
    worst = max(runs, key=lambda r: r["dropped"])
    for topic, (s, rc, w) in worst["rows"].items():
        print(f"       {topic:28s} sent {s:6d} received {rc:6d} written {w:6d}")


if __name__ == "__main__":
    main()
