"""IV-A in real time (sim paced by the wall clock) against the same run in lockstep.

sim_bridge, qp_controller, mcap_recorder and the scenario player run as processes on this
2-core machine. Asserted, whatever the machine's load: the simulator keeps wall-clock pace
(its /diagnostics in the bag), the constraint holds (ground truth), no QP fails.

sim_bridge and qp_controller run under SCHED_FIFO (controller_pkg.ros.process_priority).
Where that is granted (root, CAP_SYS_NICE or an rtprio limit), the loop must keep its deadlines
and its smoothness: missed deadlines < 2 %, RMS hdd within 1.5x and HF RMS hdd within 3x
lockstep's (issue 10's targets are < 0.5 % and 1.2x; measured at load 6-8 on 2 cores: 0-0.25 %
missed, RMS 1.00-1.07x, HF 0.94-1.93x; without the priority 35-52 % missed, RMS 10x, HF 40x:
the margins hold on a loaded machine and still catch a loop that lost its priority).
tests/bench/bench_realtime_iva.py prints the figures.
"""

import dataclasses
import os
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from controller_pkg.analysis.run_analysis import analyze_run
from controller_pkg.recording import BagReader
from controller_pkg.ros.scenario_runner import ProcessRun, run_processes
from controller_pkg.scenario import load_scenario


def sim_counters(bag) -> dict:
    """The last /diagnostics values of sim_bridge in the bag."""
    last = {}
    for m in BagReader(bag).messages(["/diagnostics"]):
        for status in deserialize_message(m.data, DiagnosticArray).status:
            if "sim_bridge" in status.name or status.hardware_id == "sim_bridge":
                last = {kv.key: kv.value for kv in status.values}
    return last


def start_up_misses(bag, periods: int = 40, period: float = 0.005,
                    late_wait: float = 0.004) -> int:
    """States among the run's first ``periods`` whose command missed its deadline.

    From the publish times in the bag: state i is due at state 0's publish time plus
    (i + 1) periods, a missed deadline ``late_wait`` after that (the simulator's rule; its
    counters say nothing of the first states, before it has seen the controller).
    """
    published = {"/joint_states": {}, "/joint_commands": {}}
    for m in BagReader(bag).messages(list(published)):
        stamp = deserialize_message(m.data, JointState).header.stamp
        published[m.topic].setdefault((stamp.sec, stamp.nanosec), m.publish_time_ns * 1e-9)
    states, commands = published["/joint_states"], published["/joint_commands"]
    first = sorted(states)[:periods]
    t0 = states[first[0]]
    return sum(commands.get(k, float("inf")) > t0 + (i + 1) * period + late_wait
               for i, k in enumerate(first))


def realtime_granted() -> bool:
    """Whether this process may set SCHED_FIFO (tried on itself, then undone)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except (OSError, AttributeError):
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


def test_realtime_iva_keeps_its_deadlines_and_its_smoothness(tmp_path):
    lockstep = load_scenario("scenarios/iva_collision.yaml", "adaptive_gains")
    lockstep = dataclasses.replace(lockstep, duration=5.0)
    realtime = dataclasses.replace(lockstep, sim={**lockstep.sim, "mode": "realtime"})
    runs = {}
    for name, scenario in (("lockstep", lockstep), ("realtime", realtime)):
        bag = run_processes(scenario, tmp_path / name)
        runs[name] = (analyze_run(tmp_path / name), sim_counters(bag))
    first_misses = start_up_misses(bag)
    (ls, _), (rt, counters) = runs["lockstep"], runs["realtime"]
    steps = int(counters["steps"])
    missed = int(counters["missed_deadlines"])
    pacing = float(counters["pacing_ratio_total"])
    print(f"realtime: {steps} periods, {missed} missed deadlines "
          f"({100 * missed / max(steps, 1):.2f} %), late commands {counters['late_commands']}, "
          f"pacing {pacing:.4f}x")
    assert steps > 150
    assert abs(pacing - 1.0) < 0.02
    rows = {r.row: r for r in ls.metrics.rows if r.constraint == "elbows"}
    for r in (r for r in rt.metrics.rows if r.constraint == "elbows"):
        base = rows[r.row]
        print(f"{r.row}: violation {1e3 * r.max_violation:.3f} mm (lockstep "
              f"{1e3 * base.max_violation:.3f}), RMS hdd {1e3 * r.rms_hdd:.1f} mm/s^2 "
              f"({1e3 * base.rms_hdd:.1f}), HF RMS hdd {1e3 * r.rms_hdd_hf:.1f} "
              f"({1e3 * base.rms_hdd_hf:.1f}); ratios {r.rms_hdd / base.rms_hdd:.2f}, "
              f"{r.rms_hdd_hf / base.rms_hdd_hf:.2f}")
        # the constraint was engaged, in real time as in lockstep (scored over the scenario's
        # duration: 3.6 s of 5 s in lockstep; 1.3 to 2.7 s seen in real time, where the time
        # the elbows take to reach h_d depends on the deadlines missed on the way)
        assert base.time_active > 1.0 and r.time_active > 0.5
        assert r.max_violation <= 5e-4 and base.max_violation <= 5e-4
        if realtime_granted():
            assert r.rms_hdd < 1.5 * base.rms_hdd and r.rms_hdd_hf < 3.0 * base.rms_hdd_hf
    assert rt.metrics.qp_failures == 0
    print(f"realtime: {first_misses} of the first 40 states missed their deadline")
    if realtime_granted():
        assert missed < 0.02 * steps
        # the first cycle's one-time costs are paid before the loop starts: before, they made
        # it 50 ms long and 4-24 of the states queued behind it missed (every run of 8); after,
        # 0 in 22 runs at loads 2.6-5.7 (a mid-run stall of 20-120 ms, seen once in 3-4 runs,
        # could land here: 2 allowed)
        assert first_misses <= 2


def test_loop_processes_get_sched_fifo_when_the_loop_starts_not_during_start_up(tmp_path):
    if not realtime_granted():
        pytest.skip("SCHED_FIFO is not granted here")
    scenario = load_scenario("scenarios/iva_collision.yaml", "adaptive_gains")
    run = ProcessRun(dataclasses.replace(scenario, sim={**scenario.sim, "mode": "realtime"}),
                     tmp_path / "run")
    run.launch()
    try:
        time.sleep(1.0)  # the nodes are importing, building their models, starting DDS
        assert {name: policies(p.pid) for name, p in run.procs.items()} == {
            name: {os.SCHED_OTHER} for name in run.procs}
        run._make_loop_realtime()
        assert {name: policies(p.pid) for name, p in run.procs.items()} == {
            "mcap_recorder": {os.SCHED_OTHER}, "sim_bridge": {os.SCHED_FIFO},
            "qp_controller": {os.SCHED_FIFO}}
    finally:
        run.close()


def policies(pid: int) -> set[int]:
    """The scheduling policies of every thread of ``pid``."""
    found = set()
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            found.add(os.sched_getscheduler(int(tid)))
        except ProcessLookupError:
            pass
    return found
