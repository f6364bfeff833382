"""Real-time scheduling of the control loop's processes (Linux ``SCHED_FIFO``), when allowed.

On a loaded 2-core machine a 5 ms loop of two Python processes misses its deadlines because
the kernel shares the cores fairly with whatever else runs: a cycle of 1-2 ms of work waits
behind other processes' time slices. A robot's control stack runs its loop under a real-time
policy for this reason (ros2_control's ``realtime_tools`` uses ``SCHED_FIFO``). Here the
simulator (the robot's drivers) and the controller get it in real-time runs; the recorder and
the scenario player stay at normal priority (they have buffers, the loop has none). The kernel's
real-time throttling (``sched_rt_runtime_us``, 95 % by default) still leaves the other
processes some CPU should a loop never block.

The policy is set on the process right after it is started, before it creates its threads
(DDS, pacing), which inherit it. Without the privilege (``EPERM``: not root, no
``CAP_SYS_NICE``, no rtprio limit) the process runs at normal priority and the caller is told.
"""

import os

#: SCHED_FIFO priority of the loop's processes in real-time runs (1-99; ros2_control uses 50).
DEFAULT_PRIORITY = 50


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
