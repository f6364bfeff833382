r"""Real time: the simulation follows the wall clock; late commands act when they arrive.

State k is published at the deadline of period k-1; the command answering it (stamp
:math:`t_k`) is due at the deadline :math:`d_k` of the :class:`~sim_bridge.pacing.Pacer`
(absolute schedule: catch-up, never drift; overruns and resyncs counted).

- **On time** (arrived before :math:`d_k`): at :math:`d_k` the period is advanced under it as in
  lockstep (zero-order hold of q*, qd*), bit-identical physics, and state k+1 is published.
- **Late**: from :math:`d_k` the period's physics steps (``physics_rate / control_rate`` of
  them) are done one by one, step j at :math:`d_k + j h` (h the physics step), each under the
  latest command, extrapolated period by period along its qd* as lockstep would have applied
  the commands it predicts,

  .. math:: u = q^* + \dot q^* (t_k - t^*) \quad\text{while } t_k - t^* < \tau_{max},
            \qquad u = q^*,\ \dot q^* = 0 \text{ after}

  (:math:`t_k` the stamp of the state whose period is under way, :math:`t^*` the command's
  nominal application time: the stamp of the state it answers). Within one period the
  reference is held, as on time (zero-order hold): the held command k-1 stands in for command k
  as :math:`q^*_{k-1} + \dot q^*_{k-1} T`, and the late answer k, once in, applies as
  :math:`q^*_k` itself for the rest of its period, so a late answer moves the physics away from
  lockstep's only by the error of that prediction over the steps it was late (a continuous ramp
  :math:`q^* + \dot q^* (s_j - t^*)` ran up to one period ahead of lockstep's reference: the
  high-frequency chattering of late periods). When the late answer arrives, the remaining
  steps are done at once under it and state k+1 is published; the answer counts as a late
  command. When it has not
  arrived ``late_wait`` after :math:`d_k`, the rest of the period is done under the held command
  and it is a missed deadline (an answer arriving later still applies, extrapolated from its
  stamp). State publication is delayed by the wait only; the next deadline stays
  :math:`d_{k+1} = d_k + T`.
- Before any controller was seen, or with an actuation delay (whose pipeline works on whole
  periods), periods are advanced at their deadline without waiting.

Commands answering an older state than one already applied, or a state not yet published, are
stale (ignored, counted); an unstamped command (stamp 0) applies from now, without
extrapolation.

Thread-safety: :meth:`RealtimeDriver.submit` may be called from any thread; everything else
from one thread at a time (the node holds a lock around :meth:`poll`, :meth:`reset` and
:meth:`set_paused`). :meth:`run` is the loop of a dedicated pacing thread.
"""

import threading
from collections import deque
from collections.abc import Callable

import numpy as np

from sim_bridge.driver import Driver, TimedCommand
from sim_bridge.pacing import Pacer
from sim_bridge.simulator import Simulator


class RealtimeDriver(Driver):
    r"""Wall-clock pacing with late-command application (see the module docstring).

    Args:
        sim: the simulator driven.
        publish: publishes the current state.
        clock: wall clock in [s] (monotonic).
        resync_periods: lateness in periods beyond which the schedule is moved (a resync).
        max_extrapolation: :math:`\tau_{max}`, how long after its nominal time a command is
            extrapolated along its qd* in [s]; after that it is held (qd* = 0).
        late_wait: how long after a deadline the period waits for a late answer in [s];
            at most ``physics_steps - 1`` physics steps (larger values are cut to that).
        overrun_tolerance: lateness of the pacing itself counted as an overrun in [s]
            (None: one physics step).
        on_event: warnings, see :class:`~sim_bridge.driver.Driver`.

    Attributes:
        pacer: the schedule, with overrun and resync counts and the pacing ratio.
    """

    mode = "realtime"

    def __init__(self, sim: Simulator, publish: Callable[[], None], clock: Callable[[], float],
                 resync_periods: int = 40, max_extrapolation: float = 0.01,
                 late_wait: float = 0.004, overrun_tolerance: float | None = None,
                 on_event: Callable[[str, str], None] | None = None):
        super().__init__(sim, publish, clock, on_event)
        tolerance = sim.timestep if overrun_tolerance is None else overrun_tolerance
        self.pacer = Pacer(sim.control_period, resync_periods, tolerance)
        self.max_extrapolation = float(max_extrapolation)
        self.late_wait = min(float(late_wait), (sim.physics_steps - 1) * sim.timestep)
        self._whole_periods = sim.config.actuation_delay > 0
        self._inbox: deque[TimedCommand] = deque()
        self.wake = threading.Event()
        self._anchor = np.full(sim.n, sim.time)  # nominal application time of each command
        self._latest_stamp = -1
        self._reached = False

    # ------------------------------------------------------------------ interface
    def _start(self) -> None:
        """Publish state 0 and start the schedule: command 0 is due one period later."""
        self.pacer.start(self.clock())
        super()._start()

    def submit(self, command: TimedCommand) -> None:
        """Queue a received command and wake the pacing loop (any thread)."""
        self._inbox.append(command)
        self.wake.set()

    def poll(self, now: float) -> float:
        """Apply the commands received, advance what is due at ``now``; next wake-up time."""
        while self._inbox:
            self._take(self._inbox.popleft())
        if self.paused:
            return now + 0.05
        sim = self.sim
        while True:
            if sim.substep_count == 0:
                if now < self.pacer.deadline:
                    return self.pacer.deadline
                if not self._reached:
                    self._reach(now)
                if self.answered or not self.controller_seen or self._whole_periods:
                    sim.advance()
                    self._complete()
                    continue
            if self.answered:  # the late answer is in: the rest of the period at once
                while not sim.substep(*self.reference()):
                    pass
                self._complete()
                continue
            waited = sim.substep_count * sim.timestep
            if waited <= self.late_wait + 1e-12:
                slot = self.pacer.deadline + waited
                if slot > now:
                    return slot
            if sim.substep(*self.reference()):
                self._complete()

    def run(self, stop: threading.Event, lock: threading.Lock,
            on_error: Callable[[Exception], None] | None = None) -> None:
        """The pacing thread's loop until ``stop`` is set.

        Polls under ``lock``, then sleeps until the next wake-up or a command's arrival.
        """
        while not stop.is_set():
            try:
                with lock:
                    wake = self.poll(self.clock())
            except Exception as exc:  # keep pacing; the node reports it
                if on_error is None:
                    raise
                on_error(exc)
                wake = self.clock() + self.sim.control_period
            delay = wake - self.clock()
            if delay > 0:
                self.wake.wait(delay)
            self.wake.clear()

    def reset(self) -> str:
        """Back to state 0; the schedule restarts from now (the time spent is not counted)."""
        self.pacer.pause(self.clock())
        self._inbox.clear()
        message = super().reset()
        now = self.clock()
        self.pacer.resume(now)
        self.pacer.restart_period(now)
        self._anchor[:] = self.sim.time
        self._latest_stamp = -1
        self._reached = False
        self.wake.set()
        return message

    def set_paused(self, paused: bool) -> None:
        """Pause or resume the schedule (the paused time is not counted)."""
        super().set_paused(paused)
        if paused:
            self.pacer.pause(self.clock())
        else:
            self.pacer.resume(self.clock())
        self.wake.set()

    # ------------------------------------------------------------------ reference
    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        """Servo reference (q*, qd*) for the next physics step of a late period.

        Returns:
            Positions in [rad] and velocities in [rad/s], shape (n,) each.
        """
        sim = self.sim
        tau = np.maximum(sim.time - self._anchor, 0.0)  # whole periods: held within one
        live = tau < self.max_extrapolation - 1e-9
        qd = np.where(live, sim.command_velocity, 0.0)
        q = sim.command_position + qd * tau
        return np.clip(q, sim.guard.q_min, sim.guard.q_max), qd

    # ------------------------------------------------------------------ internals
    def _take(self, command: TimedCommand) -> None:
        sim, stamp = self.sim, command.stamp_ns
        pending = sim.time_ns
        if stamp != 0 and (stamp < self._latest_stamp or stamp > pending):
            self.counters.stale_commands += 1
            return
        guarded = self.accept(command)
        if guarded is None:
            return
        self.controller_seen = True
        sel = slice(None) if guarded.index is None else guarded.index
        self._anchor[sel] = stamp * 1e-9 if stamp else sim.substep_time
        if stamp == 0:
            return
        self._latest_stamp = stamp
        if stamp == pending:
            if command.arrival > self.pacer.deadline and not self.answered:
                self._late(command, "late")
            self.answered = True
        else:  # answers a state whose period is over
            self._late(command, "after its period")

    def _late(self, command: TimedCommand, how: str) -> None:
        self.counters.late_commands += 1
        due = self.pacer.deadline - (self.sim.time_ns - command.stamp_ns) * 1e-9
        self.on_event("late_command",
                      f"joint_commands for t={command.stamp_ns * 1e-9:.3f} s arrived {how}, "
                      f"{(command.arrival - due) * 1e3:.1f} ms after its deadline "
                      f"({self.counters.late_commands} late commands)")

    def _reach(self, now: float) -> None:
        resyncs = self.pacer.resyncs
        late = self.pacer.reach(now)
        self._reached = True
        if self.pacer.resyncs != resyncs:
            self.on_event("resync", f"pacing {late * 1e3:.0f} ms behind the wall clock: "
                                    f"schedule moved ({self.pacer.resyncs} resyncs)")
        elif late > self.pacer.tolerance:
            self.on_event("overrun", f"period started {late * 1e3:.1f} ms after its deadline "
                                     f"({self.pacer.overruns} overruns)")

    def _complete(self) -> None:
        c = self.counters
        c.steps += 1
        if self.controller_seen and not self.answered:
            c.missed_deadlines += 1
            self.on_event("missed_deadline",
                          f"no joint_commands for t={self.sim.time - self.sim.control_period:.3f}"
                          f" s by its deadline: held the last command "
                          f"({c.missed_deadlines} missed deadlines)")
        self.pacer.complete()
        self._reached = False
        self.publish()
