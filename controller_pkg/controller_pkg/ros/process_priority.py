"""Real-time scheduling of the control loop's processes (Linux ``SCHED_FIFO``), when allowed.

On a loaded 2-core machine a 5 ms loop of two Python processes misses its deadlines because
the kernel shares the cores fairly with whatever else runs: a cycle of 1-2 ms of work waits
behind other processes' time slices. A robot's control stack runs its loop under a real-time
policy for this reason (ros2_control's ``realtime_tools`` uses ``SCHED_FIFO``). Here the
simulator (the robot's drivers) and the controller get it in real-time runs; the recorder and
the scenario player stay at normal priority (they have buffers, the loop has none). The kernel's
real-time throttling (``sched_rt_runtime_us``, 95 % by default) still leaves the other
processes some CPU should a loop never block.

run_scenario sets the policy once the processes are ready, just before the loop starts, on
every thread (:func:`promote`; threads created later inherit it), not when they are spawned:
a node's start-up (imports, models, about 2.5 CPU-s) under SCHED_FIFO holds a core against
every other loop at the same priority (another run on the machine; SCHED_FIFO has no time
slice between equals). :func:`make_realtime` sets it on a process as it starts (benchmarks
that time the loop alone). Without the privilege (``EPERM``: not root, no ``CAP_SYS_NICE``, no
rtprio limit) the process runs at normal priority and the caller is told.

A run's nodes started while another run plays (``run_scenario --formulation a,b,c``) start in
the background (:func:`make_background`, nice 19): their start-up then takes the core the
playing loop leaves idle rather than half of the loop's own; when their turn comes,
:func:`promote` gives every thread of theirs nice 0 back, which needs the privilege too.
Without it (:func:`can_promote`) they start at normal priority.

A core each (:func:`loop_cpus`, :func:`pin`): the simulator and the controller run on two
different CPUs, every thread of each, so the machine's other work cannot push them onto one
core together (a lockstep loop is a relay, state -> controller -> command -> simulator: what
each does after its answer, the simulator's ground truth and /tf, the controller's constraint
states, viewer topics and status, then overlaps the other's turn instead of delaying it).
Measured on this 2-core machine (interleaved pairs, ``bench_closed_loop.py --vs-unpinned``):
under other load (4.8-6.9) lockstep 2.59x real time against 1.71x (pairs 1.24-1.56), with the
recorder 2.25x against 1.43x (1.36-1.68); on an idle machine (load 1) the same, 2.78x against
2.88x (0.95-0.99), with the recorder 0.91-1.09. The recorder and the scenario player stay free
to run on any core.
"""

import os
import resource

#: SCHED_FIFO priority of the loop's processes in real-time runs (1-99; ros2_control uses 50).
DEFAULT_PRIORITY = 50


#: Nice value of a run's nodes while they start beside another run's loop.
BACKGROUND_NICE = 19


def can_promote() -> bool:
    """Whether this process may raise a process's priority back (root or RLIMIT_NICE >= 20)."""
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_NICE)[0] >= 20


def make_background(pid: int) -> str:
    """Run process ``pid`` (and the threads it creates from now on) at nice 19.

    Returns:
        "" when done, otherwise why not (it keeps its priority).
    """
    try:
        os.setpriority(os.PRIO_PROCESS, pid, BACKGROUND_NICE)
    except OSError as exc:
        return f"nice {BACKGROUND_NICE} refused ({exc.strerror})"
    return ""


def _each_thread(pid: int, set_one, refused: str) -> str:
    """``set_one(tid)`` on every thread of process ``pid`` (``/proc/<pid>/task``).

    Returns:
        "" when done, otherwise why not (``refused`` and the error, for the first refusal).
    """
    try:
        threads = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
    except OSError as exc:
        return f"its threads are not readable ({exc.strerror})"
    for tid in threads:
        try:
            set_one(tid)
        except ProcessLookupError:
            continue  # the thread ended meanwhile
        except OSError as exc:
            return f"{refused} refused ({exc.strerror})"
    return ""


def promote(pid: int, priority: int = 0) -> str:
    """Give every thread of process ``pid`` nice 0, or SCHED_FIFO ``priority`` if > 0.

    Linux keeps the policy and the nice value per thread, and a process's DDS threads exist
    once it started: each one (``/proc/<pid>/task``) is set.

    Returns:
        "" when granted, otherwise why not (for the first thread refused).
    """
    def set_one(tid: int) -> None:
        os.setpriority(os.PRIO_PROCESS, tid, 0)
        if priority:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))

    return _each_thread(pid, set_one, f"priority {priority or 'nice 0'}")


def loop_cpus() -> tuple[int, int] | None:
    """(simulator's CPU, controller's CPU): the first two this process may use; None with one."""
    allowed = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    return (allowed[0], allowed[1]) if len(allowed) >= 2 else None


def pin(pid: int, cpu: int) -> str:
    """Run every thread of process ``pid`` (and those it creates from now on) on CPU ``cpu``.

    Returns:
        "" when done, otherwise why not (the process keeps running on any CPU).
    """
    return _each_thread(pid, lambda tid: os.sched_setaffinity(tid, {cpu}), f"CPU {cpu}")


def make_realtime(pid: int, priority: int = DEFAULT_PRIORITY) -> str:
    """Run process ``pid`` (and the threads it creates from now on) under SCHED_FIFO.

    Args:
        pid: the process.
        priority: SCHED_FIFO priority, 1 to 99.

    Returns:
        "" when granted, otherwise why not (the process keeps its normal priority).

    Raises:
        ValueError: priority out of 1-99.
    """
    if not 1 <= priority <= 99:
        raise ValueError(f"real-time priority must be in 1-99, got {priority}")
    if not hasattr(os, "sched_setscheduler"):
        return "no SCHED_FIFO on this platform"
    try:
        os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:  # EPERM without the privilege; ESRCH if it already exited
        return f"SCHED_FIFO {priority} refused ({exc.strerror})"
    return ""
