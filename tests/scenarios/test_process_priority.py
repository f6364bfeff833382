"""A run's nodes started beside another run's loop start at nice 19 and get their priority back,
on every thread, at their turn (controller_pkg.ros.process_priority, run_scenario's sequences)."""

import os
import subprocess
import sys
import time

import pytest

from controller_pkg.ros.process_priority import (
    BACKGROUND_NICE,
    can_promote,
    make_background,
    promote,
)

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
