"""A run's nodes started beside another run's loop start at nice 19 and get their priority back,
on every thread, at their turn; the loop's two processes get a CPU each, every thread
(controller_pkg.ros.process_priority, run_scenario's sequences)."""

import os
import subprocess
import sys
import time

import pytest

from controller_pkg.ros.process_priority import (
    BACKGROUND_NICE,
    can_promote,
    loop_cpus,
    make_background,
    pin,
    promote,
)
from controller_pkg.ros.scenario_runner import parse_cpus

# a process that starts two threads after a moment (as a node's DDS threads start after its
# imports), then waits
CHILD = """
import threading, time
time.sleep(0.3)
for _ in range(2):
    threading.Thread(target=time.sleep, args=(30,), daemon=True).start()
print("threads", flush=True)
time.sleep(30)
"""


def nice_of_threads(pid: int) -> dict[int, int]:
    return {int(t): os.getpriority(os.PRIO_PROCESS, int(t))
            for t in os.listdir(f"/proc/{pid}/task")}


@pytest.mark.skipif(not can_promote(), reason="raising a priority back needs root or "
                    "RLIMIT_NICE >= 20")
def test_background_then_promoted_on_every_thread():
    child = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, text=True)
    try:
        assert make_background(child.pid) == ""
        assert child.stdout.readline().strip() == "threads"
        before = nice_of_threads(child.pid)
        assert len(before) == 3 and set(before.values()) == {BACKGROUND_NICE}  # inherited
        assert promote(child.pid) == ""
        after = nice_of_threads(child.pid)
        assert after.keys() == before.keys() and set(after.values()) == {0}
    finally:
        child.kill()
        child.wait()


def test_promote_names_a_process_that_is_gone():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    time.sleep(0.05)
    assert "not readable" in promote(child.pid)


def cpus_of_threads(pid: int) -> dict[int, set[int]]:
    return {int(t): os.sched_getaffinity(int(t)) for t in os.listdir(f"/proc/{pid}/task")}


# a process with a thread, that starts another one when told (a node's later threads)
CHILD_THREADS = """
import sys, threading, time
threading.Thread(target=time.sleep, args=(30,), daemon=True).start()
print("one", flush=True)
sys.stdin.readline()
threading.Thread(target=time.sleep, args=(30,), daemon=True).start()
print("two", flush=True)
time.sleep(30)
"""


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs")
def test_pinned_on_every_thread_existing_and_later():
    cpu = loop_cpus()[1]
    child = subprocess.Popen([sys.executable, "-c", CHILD_THREADS], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "one"
        assert pin(child.pid, cpu) == ""
        assert set(map(frozenset, cpus_of_threads(child.pid).values())) == {frozenset({cpu})}
        child.stdin.write("go\n")
        child.stdin.flush()
        assert child.stdout.readline().strip() == "two"
        threads = cpus_of_threads(child.pid)
        assert len(threads) == 3 and all(c == {cpu} for c in threads.values())
    finally:
        child.kill()
        child.wait()
    assert "not readable" in pin(child.pid, cpu)


def test_loop_cpus_and_the_cpus_option():
    allowed = sorted(os.sched_getaffinity(0))
    assert loop_cpus() == (tuple(allowed[:2]) if len(allowed) >= 2 else None)
    assert parse_cpus("auto") == "auto" and parse_cpus("none") is None
    if len(allowed) >= 2:
        assert parse_cpus(f"{allowed[1]},{allowed[0]}") == (allowed[1], allowed[0])
    for bad in ("0,0", "0", "0,1,2", "x,1", f"0,{max(allowed) + 1}"):
        with pytest.raises(ValueError, match="expected"):
            parse_cpus(bad)
