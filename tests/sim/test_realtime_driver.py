"""The real-time driver on a fake wall clock (no ROS, no thread): on-time answers give the
lockstep physics, a late answer acts from the next physics step (the held command extrapolated
period by period along its qd* until then), missed answers and stalls keep the absolute
schedule, counters say what happened."""

import numpy as np
import pytest

from sim_bridge.driver import TimedCommand
from sim_bridge.realtime_driver import RealtimeDriver
from sim_bridge.simulator import Simulator, SimulatorConfig

T, H = 0.005, 0.001  # control period, physics step [s]
T0 = 100.0  # wall time of the start (state 0 published) [s]


class Clock:
    def __init__(self, t):
        self.t = t

    def __call__(self):
        return self.t


def _sim(robot, gains, **kwargs):
    from controller_pkg.robot_model import JVRC1_HALF_SITTING

    kp, kv, arm = gains
    return Simulator(robot, SimulatorConfig(kp=kp, kv=kv, armature=arm,
                                            initial_posture=JVRC1_HALF_SITTING, **kwargs))


class Rig:
    """A driver on a fake clock, recording publications and the servo reference of each
    physics step."""

    def __init__(self, robot, gains, sim_kwargs=None, paused=False, **kwargs):
        self.sim = _sim(robot, gains, **(sim_kwargs or {}))
        self.clock = Clock(T0)
        self.published = []  # (state index, stamp ns, wall time)
        self.steps = []  # (sim time of the step, q*, qd*) per physics step of late periods
        self.periods = []  # sim time of the periods advanced whole (zero-order hold)
        sim = self.sim
        substep, advance = sim.substep, sim.advance

        def recorded_substep(q, qd):
            self.steps.append((sim.substep_time, q.copy(), qd.copy()))
            return substep(q, qd)

        def recorded_advance():
            self.periods.append(sim.time)
            advance()

        sim.substep, sim.advance = recorded_substep, recorded_advance
        self.driver = RealtimeDriver(
            sim, lambda: self.published.append((sim.step_count, sim.time_ns, self.clock.t)),
            self.clock, **kwargs)
        self.driver.start(paused=paused)

    def deadline(self, k):
        """Wall time command k is due (the schedule, not the driver's view of it)."""
        return T0 + (k + 1) * T

    def run_to(self, t):
        """Advance the fake clock to ``t``, polling at every wake-up the driver asks for."""
        while True:
            wake = self.driver.poll(self.clock.t)
            if wake >= t:
                break
            self.clock.t = wake
        self.clock.t = t
        self.driver.poll(t)

    def answer(self, q, qd=None, at=None, stamp=None, names=None):
        """Deliver a command at wall time ``at`` (default: now), answering the pending state."""
        if at is not None:
            self.run_to(at)
        stamp = self.sim.time_ns if stamp is None else stamp
        names = self.sim.joint_names if names is None else names
        qd = np.zeros(len(q)) if qd is None else qd
        self.driver.submit(TimedCommand(tuple(names), np.asarray(q, float),
                                        np.asarray(qd, float), stamp, self.clock.t))
        self.driver.poll(self.clock.t)


def _motion(sim, k):
    """A smooth command for period k: the left shoulder swinging, with its velocity."""
    j = 15
    q, qd = sim.q_initial.copy(), np.zeros(sim.n)
    q[j] += 0.05 * np.sin(0.2 * k)
    qd[j] = 0.05 * 0.2 / T * np.cos(0.2 * k)
    return q, qd


def test_on_time_answers_give_the_lockstep_physics_on_the_schedule(robot, gains):
    rig = Rig(robot, gains)
    lock = _sim(robot, gains)
    for k in range(40):
        q, qd = _motion(rig.sim, k)
        rig.answer(q, qd, at=rig.deadline(k) - T + 0.0012)  # 1.2 ms after the state
        lock.set_command(q, qd)
        lock.advance()
        rig.run_to(rig.deadline(k))
    c = rig.driver.counters
    assert c.steps == 40 and c.late_commands == 0 and c.missed_deadlines == 0
    assert rig.steps == [] and len(rig.periods) == 40  # whole periods, as in lockstep
    np.testing.assert_array_equal(rig.sim.data.qpos, lock.data.qpos)  # bit-identical
    np.testing.assert_array_equal(rig.sim.data.qvel, lock.data.qvel)
    walls = np.array([w for _, _, w in rig.published])
    np.testing.assert_allclose(walls, T0 + T * np.arange(41), atol=1e-9)  # on the deadlines
    assert [s for _, s, _ in rig.published] == [1_000_000_000 + 5_000_000 * k for k in range(41)]
    assert rig.driver.pacer.overruns == 0 and rig.driver.pacer.ratio(rig.clock.t) == \
        pytest.approx(1.0)


def test_a_late_answer_acts_from_the_next_physics_step_held_within_its_period(robot, gains):
    rig = Rig(robot, gains)
    for k in range(5):
        rig.answer(*_motion(rig.sim, k), at=rig.deadline(k) - T + 0.001)
    q4, qd4 = _motion(rig.sim, 4)
    t4 = rig.sim.time  # nominal time of command 4 (the stamp of state 4)
    late = 0.0025
    q5, qd5 = _motion(rig.sim, 5)
    rig.run_to(rig.deadline(5) + late)  # state 5's answer is 2.5 ms late
    t5 = rig.sim.time
    assert rig.sim.substep_count == 3  # physics steps at +0, +1, +2 ms done, waiting
    rig.answer(q5, qd5)
    c = rig.driver.counters
    assert c.late_commands == 1 and c.missed_deadlines == 0
    steps = rig.steps
    assert len(steps) == 5
    for j, (s, q, qd) in enumerate(steps):
        assert s == pytest.approx(t5 + j * H)
        if j < 3:  # before the answer: command 4 extrapolated one period along its qd*
            np.testing.assert_allclose(q, q4 + qd4 * (t5 - t4), atol=1e-12)
            np.testing.assert_allclose(qd, qd4)
        else:  # from the step after its arrival: command 5, as lockstep holds it
            np.testing.assert_allclose(q, q5, atol=1e-12)
            np.testing.assert_allclose(qd, qd5)
    # state 6 goes out when the late answer is in, not a period later; the schedule holds
    assert rig.published[-1][0] == 6 and rig.published[-1][2] == pytest.approx(
        rig.deadline(5) + late)
    assert rig.driver.pacer.deadline == pytest.approx(rig.deadline(6))
    rig.answer(*_motion(rig.sim, 6), at=rig.deadline(6) - 0.001)
    rig.run_to(rig.deadline(6))
    assert len(rig.steps) == 5 and rig.driver.counters.late_commands == 1  # on time again


def test_late_answers_on_a_line_give_the_lockstep_physics(robot, gains):
    """Commands whose qd* predicts the next one exactly (a joint moving at constant speed):
    late answers then apply as lockstep applies them, to rounding."""
    rig = Rig(robot, gains)
    lock = _sim(robot, gains)
    j, v = 15, 0.4  # left shoulder at 0.4 rad/s

    def line(k):
        q, qd = rig.sim.q_initial.copy(), np.zeros(rig.sim.n)
        q[j] += v * T * (k + 1)
        qd[j] = v
        return q, qd

    late = {5: 0.0025, 6: 0.0035, 12: 0.0015, 20: 0.0030}
    for k in range(30):
        q, qd = line(k)
        at = rig.deadline(k) + late[k] if k in late else rig.deadline(k) - T + 0.001
        rig.answer(q, qd, at=at)
        lock.set_command(q, qd)
        lock.advance()
        rig.run_to(rig.deadline(k))
    assert rig.driver.counters.late_commands == len(late)
    assert rig.driver.counters.missed_deadlines == 0
    assert len(rig.steps) == 5 * len(late)  # those periods were done step by step
    np.testing.assert_allclose(rig.sim.data.qpos, lock.data.qpos, atol=1e-9)
    np.testing.assert_allclose(rig.sim.data.qvel, lock.data.qvel, atol=1e-7)


def test_an_answer_that_never_comes_is_missed_and_applies_when_it_does(robot, gains):
    rig = Rig(robot, gains)
    for k in range(3):
        rig.answer(*_motion(rig.sim, k), at=rig.deadline(k) - T + 0.001)
    rig.run_to(rig.deadline(2))  # state 3 pending
    q3, qd3 = _motion(rig.sim, 3)
    stamp3 = rig.sim.time_ns
    rig.run_to(rig.deadline(3) + 0.0045)  # no answer within the wait
    c = rig.driver.counters
    assert c.missed_deadlines == 1 and c.late_commands == 0 and c.steps == 4
    assert rig.published[-1][2] == pytest.approx(rig.deadline(3) + 0.004)  # waited 4 ms
    assert rig.driver.pacer.deadline == pytest.approx(rig.deadline(4))  # no drift
    rig.answer(q3, qd3, stamp=stamp3)  # the answer to state 3, after its period
    assert c.late_commands == 1 and c.stale_commands == 0
    rig.run_to(rig.deadline(4) + 0.0015)  # state 4 unanswered: command 3 extrapolated
    s, q, qd = rig.steps[-1]
    np.testing.assert_allclose(q, q3 + qd3 * T, atol=1e-12)  # one period after its own
    np.testing.assert_allclose(qd, qd3)


def test_a_dead_controller_is_extrapolated_then_held_without_velocity(robot, gains):
    rig = Rig(robot, gains, max_extrapolation=0.01)
    for k in range(3):
        rig.answer(*_motion(rig.sim, k), at=rig.deadline(k) - T + 0.001)
    q2, qd2 = _motion(rig.sim, 2)
    t2 = rig.sim.time  # state 2 is pending, answered by command 2; then nothing
    rig.run_to(rig.deadline(8))
    assert rig.driver.counters.missed_deadlines == 5  # periods 3-7; 8 is under way
    for s, q, qd in rig.steps:
        tau = T * np.floor((s - t2) / T + 1e-6)  # whole periods since its own
        if tau < 0.01 - 1e-9:
            np.testing.assert_allclose(q, q2 + qd2 * tau, atol=1e-12)
        else:
            np.testing.assert_array_equal(q, q2)
            np.testing.assert_array_equal(qd, 0.0)
    assert {round(s - t2, 6) for s, _, _ in rig.steps} >= {0.005, 0.009, 0.01, 0.02}


def test_a_stall_catches_up_on_the_schedule_and_counts_overruns(robot, gains):
    rig = Rig(robot, gains)
    for k in range(3):
        rig.answer(*_motion(rig.sim, k), at=rig.deadline(k) - T + 0.001)
    rig.clock.t = rig.deadline(5) + 0.0025  # the loop did not run for 4.5 periods
    rig.driver.poll(rig.clock.t)
    p, c = rig.driver.pacer, rig.driver.counters
    # periods 2 (answered), 3 and 4 (not) done at once; 5 is 2.5 ms past its deadline: its
    # physics steps of +0, +1, +2 ms are done, the next is at +3 ms
    assert c.steps == 5 and c.missed_deadlines == 2 and rig.sim.substep_count == 3
    assert p.overruns == 4 and p.resyncs == 0
    assert p.deadline == pytest.approx(rig.deadline(5))  # still the schedule: no drift
    rig.run_to(rig.deadline(6))
    assert c.steps == 6 and p.deadline == pytest.approx(rig.deadline(6))
    assert rig.published[-1][2] == pytest.approx(rig.deadline(5) + 0.004)


def test_a_hopeless_stall_resynchronises_once(robot, gains):
    rig = Rig(robot, gains, resync_periods=10)
    for k in range(3):
        rig.answer(*_motion(rig.sim, k), at=rig.deadline(k) - T + 0.001)
    stall = rig.deadline(2) + 0.2  # 40 periods late
    rig.clock.t = stall
    rig.driver.poll(stall)
    p, c = rig.driver.pacer, rig.driver.counters
    assert p.resyncs == 1 and c.steps == 3  # period 2 (answered) only, not 40 in a burst
    assert p.deadline == pytest.approx(stall + T)  # the schedule restarts from now
    rig.answer(*_motion(rig.sim, 3), at=stall + 0.001)
    rig.run_to(stall + T)
    assert c.steps == 4 and c.missed_deadlines == 0 and p.resyncs == 1
    assert p.ratio(rig.clock.t) < 0.2  # the lost time is reported, not hidden


def test_stale_future_and_unstamped_commands(robot, gains):
    rig = Rig(robot, gains)
    q = rig.sim.q_initial
    rig.answer(q, at=T0 + 0.001)
    rig.run_to(rig.deadline(0))
    rig.answer(q)  # answers state 1
    c = rig.driver.counters
    rig.answer(q + 0.01, stamp=rig.sim.time_ns + 5_000_000)  # a state not yet published
    assert c.stale_commands == 1
    rig.answer(q, stamp=1_000_000_000)  # answers state 0, older than the command applied
    assert c.stale_commands == 2 and c.commands_accepted == 2
    rig.run_to(rig.deadline(1))
    rig.answer(q + 0.01, stamp=0)  # unstamped: applies from now, counted as no answer
    assert c.commands_accepted == 3 and not rig.driver.answered
    np.testing.assert_allclose(rig.sim.command_position, q + 0.01)


def test_no_wait_before_a_controller_or_with_an_actuation_delay(robot, gains):
    rig = Rig(robot, gains)
    rig.run_to(rig.deadline(9))
    assert rig.driver.counters.steps == 10 and rig.driver.counters.missed_deadlines == 0
    assert rig.steps == [] and [w for _, _, w in rig.published][-1] == pytest.approx(
        rig.deadline(9))
    delayed = Rig(robot, gains, sim_kwargs={"actuation_delay": 1})
    delayed.answer(delayed.sim.q_initial, at=T0 + 0.001)
    delayed.run_to(delayed.deadline(5))
    assert delayed.steps == [] and delayed.driver.counters.missed_deadlines == 5


def test_a_paused_start_starts_the_schedule_at_the_first_resume(robot, gains):
    rig = Rig(robot, gains, paused=True)
    rig.run_to(T0 + 1.0)
    assert rig.published == [] and rig.driver.counters.steps == 0
    rig.driver.set_paused(False)
    resumed = rig.clock.t
    assert rig.published == [(0, 1_000_000_000, resumed)]
    for k in range(20):
        rig.answer(rig.sim.q_initial, at=resumed + k * T + 0.002)
    rig.run_to(resumed + 20 * T)
    # the schedule starts at the resume: nothing of the paused second is a missed deadline
    assert rig.driver.counters.steps == 20 and rig.driver.counters.missed_deadlines == 0


def test_pause_and_reset(robot, gains):
    rig = Rig(robot, gains)
    for k in range(4):
        rig.answer(rig.sim.q_initial, at=rig.deadline(k) - T + 0.001)
    rig.driver.set_paused(True)
    steps = rig.driver.counters.steps
    rig.run_to(rig.clock.t + 0.5)
    assert rig.driver.counters.steps == steps
    rig.driver.set_paused(False)
    resumed = rig.clock.t
    for k in range(100):
        rig.answer(rig.sim.q_initial, at=resumed + k * T + 0.002)
    rig.run_to(resumed + 100 * T)
    assert rig.driver.counters.steps == steps + 100  # every period on time after the pause
    assert rig.driver.counters.missed_deadlines == 0 and rig.driver.pacer.overruns == 0
    assert rig.driver.pacer.ratio(rig.clock.t) == pytest.approx(1.0, abs=0.01)
    before = rig.sim.time_ns
    message = rig.driver.reset()
    assert "state 0 at t=1.000 s" in message and rig.published[-1][1] == 1_000_000_000
    rig.answer(rig.sim.q_initial, stamp=before)  # answers a state from before the reset
    assert rig.driver.counters.stale_commands == 1
    rig.answer(rig.sim.q_initial)
    rig.run_to(rig.clock.t + T)
    assert rig.published[-1][1] == 1_005_000_000 and rig.driver.counters.resets == 1


def _tilt(quat_xyzw):
    x, y, _, _ = quat_xyzw
    return 2 * np.arcsin(min(1.0, np.hypot(x, y)))


def test_one_command_at_1000_rad_s_then_silence_does_not_knock_the_robot_over(robot, gains):
    rig = Rig(robot, gains)
    z0 = rig.sim.ground_truth().base_position[2]
    rig.answer(rig.sim.q_initial, np.full(rig.sim.n, 1000.0), at=T0 + 0.001)
    worst = 0.0
    for k in range(400):  # 2 s without another command
        rig.run_to(rig.deadline(k + 1))
        gt = rig.sim.ground_truth()
        worst = max(worst, _tilt(gt.base_orientation_xyzw))
        assert z0 - gt.base_position[2] < 0.05
    print(f"max tilt {np.degrees(worst):.2f} deg")
    assert worst < np.radians(10)
    assert rig.sim.guard.clamped["velocity_limit"] == 1
