r"""What moves the simulation: the base of the lockstep and real-time drivers (no ROS).

A driver owns the timing of one :class:`~sim_bridge.simulator.Simulator`: it takes the
commands (:class:`TimedCommand`, a JointState's content with its arrival time), passes them
through the simulator's command guard, decides when a control period is advanced and calls
``publish`` after every state change, so that state k (stamp :math:`t_k`) is answered by the
command stamped :math:`t_k`:

.. math:: \text{state}_k \xrightarrow{\text{controller}} \text{command}(t_k)
          \xrightarrow{\text{one period}} \text{state}_{k+1}

Subclasses say *when* (:class:`~sim_bridge.lockstep_driver.LockstepDriver`: on the answer;
:class:`~sim_bridge.realtime_driver.RealtimeDriver`: on the wall clock). Anything worth a
warning is reported through ``on_event(kind, text)``; counters are plain attributes.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sim_bridge.command_guard import GuardedCommand
from sim_bridge.errors import CommandRejected
from sim_bridge.simulator import Simulator


@dataclass(frozen=True)
class TimedCommand:
    """One joint command as received.

    Attributes:
        names: joint names, shape (m,).
        position: q* in [rad], shape (m,).
        velocity: qd* in [rad/s], shape (m,), or empty (0).
        stamp_ns: header stamp in [ns]: the stamp of the state it answers (0: unstamped).
        arrival: wall-clock time of receipt in [s] (the driver's clock).
    """

    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    stamp_ns: int
    arrival: float


@dataclass
class DriveCounters:
    """What a driver counts (cumulative over resets).

    Attributes:
        steps: control periods advanced.
        missed_deadlines: periods advanced without the command answering their state (once a
            controller was seen).
        late_commands: answers that arrived after their deadline (real time).
        commands_accepted: commands taken (clamped or not).
        stale_commands: commands ignored: their stamp answers no pending state.
        unreadable_commands: commands whose bytes were no JointState (ignored).
        resets: resets to the initial posture.
    """

    steps: int = 0
    missed_deadlines: int = 0
    late_commands: int = 0
    commands_accepted: int = 0
    stale_commands: int = 0
    unreadable_commands: int = 0
    resets: int = 0


class Driver:
    """Command intake and counting shared by the drivers.

    Args:
        sim: the simulator driven.
        publish: called after each state change (publishes state ``sim.step_count``).
        clock: wall clock in [s] (``time.monotonic``; a fake one in tests).
        on_event: ``on_event(kind, text)`` for warnings; kind is a rejection or clamp kind
            of the guard, or ``missed_deadline``, ``late_command``, ``overrun``, ``resync``.

    Attributes:
        counters: the driver's counters.
        controller_seen: a command was received (missed deadlines count from then on).
        answered: the pending state got its command.
        paused: no period advances while paused.
        last_publish: wall time of the last state publication in [s].
    """

    mode = ""

    def __init__(self, sim: Simulator, publish: Callable[[], None], clock: Callable[[], float],
                 on_event: Callable[[str, str], None] | None = None):
        self.sim = sim
        self._publish_cb = publish
        self.clock = clock
        self.on_event = on_event or (lambda kind, text: None)
        self.counters = DriveCounters()
        self.controller_seen = False
        self.answered = False
        self.paused = False
        self._start_pending = False
        self.last_publish = clock()

    # ------------------------------------------------------------------ interface
    def start(self, paused: bool = False) -> None:
        """Publish state 0 (the simulator is reset and settled); ``paused``: at the first resume.

        Started paused, nothing is published and no deadline runs until :meth:`set_paused`
        (False), so every node of a run can start at once while the recorder matches them.
        """
        self.paused = self._start_pending = bool(paused)
        if not paused:
            self._start()

    def _start(self) -> None:
        self.publish()

    def submit(self, command: TimedCommand) -> None:
        """Take a received command (thread-safety: see the subclass)."""
        raise NotImplementedError

    def poll(self, now: float) -> float:
        """Do what is due at wall time ``now``; returns the wall time to be polled again at."""
        raise NotImplementedError

    def reset(self) -> str:
        """Back to the initial posture, settled; state 0 is published. Returns a message."""
        self.sim.reset()
        self.counters.resets += 1
        self.publish()
        return f"reset to the initial posture; state 0 at t={self.sim.time:.3f} s"

    def set_paused(self, paused: bool) -> None:
        """Pause (True) or resume (False); the first resume of a paused start publishes state 0."""
        self.paused = bool(paused)
        if not self.paused and self._start_pending:
            self._start_pending = False
            self._start()

    # ------------------------------------------------------------------ shared steps
    def accept(self, command: TimedCommand) -> GuardedCommand | None:
        """Pass a command through the guard into the simulator; None when it was rejected."""
        guard = self.sim.guard
        try:
            guarded = self.sim.command(command.names, command.position, command.velocity)
        except CommandRejected as exc:
            self.on_event(exc.kind, f"rejected joint_commands: {exc.reason}; holding the last "
                                    f"valid command ({guard.total_rejected()} rejected so far)")
            return None
        self.counters.commands_accepted += 1
        for kind in guarded.clamped:
            self.on_event(kind, f"clamped joint_commands: {guarded.detail} "
                                f"({guard.clamped[kind]} clamped by {kind} so far)")
        return guarded

    def publish(self) -> None:
        """Publish the current state; it is pending (unanswered) from now on."""
        self.answered = False
        self.last_publish = self.clock()
        self._publish_cb()
