"""The controller process killed (SIGKILL) or stopped for 0.5 s (SIGSTOP, then SIGCONT) while
the simulator runs in real time: both nodes are processes over DDS, this test only observes.

Asserted from the simulator's ground truth and its /diagnostics: the simulator holds a safe
output (the robot stays up, no command it applies is clamped for jumping), the missing answers
are counted (missed deadlines; late or stale answers after SIGCONT); the controller's commands
never jump (after SIGCONT it re-synchronises on the measured state, counted as a state gap),
and a controller started after a kill takes over without a jump.
"""

import os
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest
import yaml
from closed_loop.harness import GroundTruth
from rosutil import spin_until
from test_fault_injection import Wire, assert_up

from controller_pkg.parameter_tree import flatten

SIM = {"mode": "realtime", "diagnostics": {"period": 0.5}}


def start_node(tmp_path, module, name, params, tag=""):
    """A node as a process (``python -m module``) on a params file; its log in tmp_path."""
    path = tmp_path / f"{name}{tag}.yaml"
    path.write_text(yaml.safe_dump({name: {"ros__parameters": flatten(params)}}))
    log = open(tmp_path / f"{name}{tag}.log", "w")  # noqa: SIM115 (closed by the process end)
    return subprocess.Popen([sys.executable, "-m", module, "--ros-args", "--params-file",
                             str(path)], stdout=log, stderr=subprocess.STDOUT)


def start_controller(tmp_path, tag=""):
    return start_node(tmp_path, "controller_pkg.ros.qp_controller", "qp_controller", {}, tag)


def stop(proc):
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGCONT)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def latest(wire, hardware_id, after=0):
    """Values (with level and message) of the newest /diagnostics status of a node."""
    for m in reversed(wire.diagnostics[after:]):
        for st in m.status:
            if st.hardware_id == hardware_id:
                level = st.level[0] if isinstance(st.level, bytes) else st.level
                return {"level": level, "message": st.message,
                        **{kv.key: kv.value for kv in st.values}}
    return None


def wait_s(executor, seconds):
    end = time.monotonic() + seconds
    spin_until(executor, lambda: time.monotonic() >= end, timeout=seconds + 1.0)


def fresh(executor, wire, hardware_id):
    """The next /diagnostics of a node (its counters now)."""
    n = len(wire.diagnostics)
    assert spin_until(executor, lambda: latest(wire, hardware_id, n) is not None, timeout=10.0)
    return latest(wire, hardware_id, n)


@pytest.fixture
def rig(tmp_path, ros_context, executor):
    """Simulator (real time) and controller processes, the robot under control for 1.5 s."""
    truth = GroundTruth(ros_context)
    executor.add_node(truth)
    wire = Wire(SimpleNamespace(truth=truth))
    procs = {"sim": start_node(tmp_path, "sim_bridge.sim_bridge_node", "sim_bridge", SIM),
             "controller": start_controller(tmp_path)}
    try:
        assert spin_until(executor, lambda: truth.status and truth.status[-1].cycle_count >= 300,
                          timeout=120.0), (tmp_path / "qp_controller.log").read_text()[-2000:]
        yield SimpleNamespace(truth=truth, wire=wire, procs=procs, tmp=tmp_path)
    finally:
        for p in procs.values():
            stop(p)


def test_stopped_controller_is_held_for_and_resynchronises_without_a_jump(rig, executor):
    wire, ctl = rig.wire, rig.procs["controller"]
    before = fresh(executor, wire, "mujoco")
    before_ctl = fresh(executor, wire, "qp_controller")
    gaps = int(before_ctl["state_gaps"])
    os.kill(ctl.pid, signal.SIGSTOP)
    wait_s(executor, 0.5)
    stopped = fresh(executor, wire, "mujoco")  # the sim kept publishing meanwhile
    os.kill(ctl.pid, signal.SIGCONT)
    cycles = rig.truth.status[-1].cycle_count
    wait_s(executor, 2.0)
    after = fresh(executor, wire, "mujoco")
    ctl_diag = fresh(executor, wire, "qp_controller")
    missed = int(after["missed_deadlines"]) - int(before["missed_deadlines"])
    answered_late = (int(after["late_commands"]) + int(after["stale_commands"])
                     - int(before["late_commands"]) - int(before["stale_commands"]))
    print(f"SIGSTOP 0.5 s: {missed} missed deadlines, {answered_late} late or stale answers, "
          f"sim diagnostics during the stop: {stopped['message']!r}; controller gaps "
          f"{gaps} -> {ctl_diag['state_gaps']}")
    # 100 periods without an answer in time (the sim's pacer may merge periods under load)
    assert missed + answered_late >= 50
    assert answered_late >= 1  # the answers to the states queued during the stop
    assert int(ctl_diag["state_gaps"]) > gaps and int(ctl_diag["events.gap"]) >= 1
    # it runs again: a quarter of the 400 periods of those 2 s at least (it ran 199 once while
    # another session's SCHED_FIFO runs held both cores; one that did not resume runs none)
    assert rig.truth.status[-1].cycle_count >= cycles + 100
    # re-synchronised on the gap (counted: the status of that cycle can be overwritten in the
    # publisher's history by the burst of statuses that follows the stop)
    assert int(ctl_diag["resyncs"]) > int(before_ctl["resyncs"])
    # nothing the sim had to cut
    assert after["clamped.rate_limit"] == before["clamped.rate_limit"]
    rig.wire.check_commands()
    assert_up(rig, "controller process", "SIGSTOP 0.5 s, SIGCONT (sim in real time)",
              f"{missed} missed deadlines held, {answered_late} late/stale answers, "
              "re-synchronised on the gap")


def test_killed_controller_is_held_and_a_new_one_takes_over_without_a_jump(rig, executor):
    wire = rig.wire
    before = fresh(executor, wire, "mujoco")
    rig.procs["controller"].send_signal(signal.SIGKILL)
    rig.procs["controller"].wait()
    wait_s(executor, 2.0)
    held = fresh(executor, wire, "mujoco")
    missed = int(held["missed_deadlines"]) - int(before["missed_deadlines"])
    print(f"SIGKILL: {missed} missed deadlines in 2 s, sim says {held['message']!r}")
    assert missed >= 300 and "missed deadlines" in held["message"] and held["level"] == 1
    n_commands = len(wire.commands)
    rig.procs["controller"] = start_controller(rig.tmp, "_2")
    assert spin_until(executor, lambda: len(wire.commands) >= n_commands + 300, timeout=120.0), \
        (rig.tmp / "qp_controller_2.log").read_text()[-2000:]
    after = fresh(executor, wire, "mujoco")
    assert after["clamped.rate_limit"] == before["clamped.rate_limit"]
    assert int(after["rejected_commands"]) == int(before["rejected_commands"])
    rig.wire.check_commands()
    assert_up(rig, "controller process", "SIGKILL, 2 s held, new controller (real time)",
              f"{missed} missed deadlines held, the new one took over")
