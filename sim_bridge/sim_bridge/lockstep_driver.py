r"""Lockstep: the simulation advances when the command answering the pending state arrives.

.. math:: \text{command}(t_k) \text{ received} \Rightarrow \text{advance one period, publish }
          \text{state}_{k+1}

Event-driven (nothing blocks, so the simulator and a controller can share one executor and
runs are deterministic). A command with another stamp, or a second answer, is stale (ignored,
counted). The watchdog (:meth:`LockstepDriver.poll`, on a wall timer) holds the last command
and advances when no answer came within ``timeout`` (a missed deadline), and, until a first
command arrived, re-publishes state 0 every ``republish_period`` instead.
"""

from collections.abc import Callable

from sim_bridge.driver import Driver, TimedCommand
from sim_bridge.simulator import Simulator


class LockstepDriver(Driver):
    """The lockstep handshake and its watchdog (see the module docstring).

    Args:
        sim: the simulator driven.
        publish: publishes the current state.
        republish: publishes the last state again (the same messages).
        clock: wall clock in [s].
        timeout: wall time to wait for an answer before holding in [s]; 0: wait forever.
        wait_for_first_command: before any command, re-publish state 0 instead of timing out.
        republish_period: re-publication period of state 0 while waiting in [s].
        on_event: warnings, see :class:`~sim_bridge.driver.Driver`.

    Not thread-safe: call everything from one thread (the executor's).
    """

    mode = "lockstep"

    def __init__(self, sim: Simulator, publish: Callable[[], None],
                 republish: Callable[[], None], clock: Callable[[], float], timeout: float,
                 wait_for_first_command: bool = True, republish_period: float = 0.05,
                 on_event: Callable[[str, str], None] | None = None):
        super().__init__(sim, publish, clock, on_event)
        self._republish_cb = republish
        self.timeout = timeout
        self.wait_for_first_command = wait_for_first_command
        self.republish_period = republish_period

    def submit(self, command: TimedCommand) -> None:
        """Advance if ``command`` answers the pending state; otherwise count it stale."""
        if command.stamp_ns != self.sim.time_ns or self.answered:
            self.counters.stale_commands += 1
            return
        self.controller_seen = True
        self.answered = True
        self.accept(command)
        if not self.paused:
            self._advance()

    def poll(self, now: float) -> float:
        """The watchdog: re-publish state 0 while waiting, or hold and advance on timeout."""
        if self.paused:
            return now + self.republish_period
        waited = now - self.last_publish
        if not self.controller_seen and self.wait_for_first_command:
            if waited >= self.republish_period:
                self.last_publish = self.clock()
                self._republish_cb()
            return self.last_publish + self.republish_period
        if self.timeout > 0 and waited >= self.timeout:
            self.counters.missed_deadlines += 1
            self.on_event("missed_deadline",
                          f"no joint_commands for t={self.sim.time:.3f} s within "
                          f"{self.timeout:g} s: holding the last command "
                          f"({self.counters.missed_deadlines} missed deadlines)")
            self._advance()
        return self.last_publish + (self.timeout or self.republish_period)

    def set_paused(self, paused: bool) -> None:
        """Pause or resume; on resume, an answer that came while paused advances at once."""
        was = self.paused
        super().set_paused(paused)
        if was and not self.paused:
            if self.answered:
                self._advance()
            else:
                self.last_publish = self.clock()  # restart the deadline

    def _advance(self) -> None:
        self.sim.advance()
        self.counters.steps += 1
        self.publish()
