"""1-D closed loop: a joint behind a stiff PD servo, each formulation against a bound.

As in DESIGN.md ("How q* is made matters"): unit inertia, position servo (kp 10000, kd 200)
simulated at 1 kHz, control at 200 Hz from an encoder (1e-4 rad quantization, 5e-5 rad noise),
finite-difference velocity; the 1-D QP  min (qdd - u)^2  s.t. the formulation's row is a clip;
the reference q*, qd* is integrated from the controller's own previous reference. The task
(P 25, D 10) aims 0.1 rad beyond the bound q_max = 0.5 (h_d = 0.1). Metrics come from the
simulated true state. Measured (seeds 0-2): adaptive holds the bound (0 violation, ends
0.55 mrad short, still converging), RMS true qdd while active 1.7 rad/s^2 against 3.1 (damper)
and 3.6 (viability); sign changes of the true velocity while active and moving 0/s against
about 2/s (damper) and 21/s (viability; viability also violates by about 0.25 mrad).
"""

import dataclasses

import numpy as np
import pytest

from controller_pkg.constraints import ConstraintKind, ConstraintRows
from controller_pkg.constraints.bound import Bound
from controller_pkg.formulations import AdaptiveGains, VelocityDamper, Viability

DT_SIM, N_SUB = 1e-3, 5
DT = DT_SIM * N_SUB
Q_MAX, TARGET, H_D = 0.5, 0.6, 0.1
RES, NOISE = 1e-4, 5e-5
VEL_FLOOR = 0.02  # [rad/s]: about the finite-difference velocity noise (RES / DT)


def simulate(form, seed=0, *, duration=3.0, kp_s=1e4, kd_s=200.0, P=25.0, D=10.0,
             target=TARGET, from_measured=False, bound_events=(), a_robot=np.inf):
    """Closed loop; returns per-1 ms arrays (q, qd, qdd, active, bound) of the true joint.

    ``from_measured``: integrate q*, qd* from the measured state instead of the reference.
    ``bound_events``: (t [s], new q_max, rate [rad/s]) commands, as a BoundCommand moves it.
    ``a_robot``: the actuator's acceleration limit [rad/s^2]: the QP's qdd is clipped to it
    (a row asking more is relaxed) and the rows carry it as their ``a_max``.
    """
    rng = np.random.default_rng(seed)
    q = qd = 0.0
    q_ref = qd_ref = 0.0
    q_prev = None
    bound, events = Bound([Q_MAX]), sorted(bound_events)
    J, drift = np.array([[-1.0]]), np.zeros(1)
    out = np.empty((int(duration / DT) * N_SUB, 5))
    i = 0
    for k in range(int(duration / DT)):
        while events and k * DT >= events[0][0]:
            _, value, rate = events.pop(0)
            bound.set(value, rate, k * DT)
        b, bd = bound.value(k * DT), bound.rate(k * DT)
        q_meas = np.round((q + NOISE * rng.standard_normal()) / RES) * RES
        qd_meas = 0.0 if q_prev is None else (q_meas - q_prev) / DT
        q_prev = q_meas
        u = -P * (q_meas - target) - D * qd_meas
        c = ConstraintRows(ConstraintKind.POSITION, b - q_meas, bd - qd_meas, J, drift,
                           np.array([q_meas]), b, bd, ("q:upper",), np.array([a_robot]))
        rows = form.rows(c, DT)
        qdd = min(u, -rows.lower[0])  # J qdd >= lower with J = -1 (lower = -inf: no clip)
        qdd = float(np.clip(qdd, -a_robot, a_robot))
        if from_measured:
            q_ref, qd_ref = q_meas + qd_meas * DT + 0.5 * qdd * DT**2, qd_meas + qdd * DT
        else:  # from the previous reference, not measured
            q_ref += qd_ref * DT + 0.5 * qdd * DT**2
            qd_ref += qdd * DT
        for j in range(N_SUB):
            acc = kp_s * (q_ref - q) + kd_s * (qd_ref - qd)
            qd += acc * DT_SIM
            q += qd * DT_SIM
            if not abs(q) < 1e3:
                return out[:i]  # diverged
            out[i] = q, qd, acc, rows.active[0], bound.value(k * DT + j * DT_SIM)[0]
            i += 1
    return out


def metrics(log):
    """(violation [rad], RMS true qdd while active [rad/s^2], sign changes/s, final gap [rad])."""
    q, qd, acc, active, _ = log.T
    active = active.astype(bool)
    moving = active & (np.abs(qd) > VEL_FLOOR)
    flips = np.count_nonzero(np.diff(np.sign(qd[moving])) != 0)
    return (max(0.0, float((q - Q_MAX).max())), float(np.sqrt(np.mean(acc[active] ** 2))),
            flips / (active.sum() * DT_SIM), float(Q_MAX - q[-500:].mean()))


@pytest.mark.parametrize("seed", [0, 1])
def test_adaptive_gains_hold_the_bound_without_chattering(seed):
    results = {
        name: metrics(simulate(make(), seed))
        for name, make in (("adaptive", lambda: AdaptiveGains(H_D)),
                           ("damper", lambda: VelocityDamper(H_D)),
                           ("viability", lambda: Viability(H_D)))
    }
    for name, (viol, rms, flips, gap) in results.items():
        print(f"{name:9s} violation {viol * 1e3:.3f} mrad  rms qdd {rms:.2f} rad/s^2  "
              f"sign changes {flips:.1f}/s  final gap {gap * 1e3:.3f} mrad")
    viol_a, rms_a, flips_a, gap_a = results["adaptive"]
    assert viol_a <= 3 * NOISE  # holds the bound within the noise level
    assert 0.0 <= gap_a < 2e-3  # and reaches it (the target lies beyond)
    # measured ratios: RMS adaptive/damper 0.54, adaptive/viability 0.46
    print("rms ratios", rms_a / results["damper"][1], rms_a / results["viability"][1])
    assert rms_a < 0.7 * results["damper"][1]
    assert rms_a < 0.7 * results["viability"][1]
    # sign changes: adaptive 0/s, damper about 2/s, viability about 21/s
    assert results["viability"][2] > 5.0 and results["damper"][2] > 0.5
    assert flips_a <= 0.2 * min(results["damper"][2], results["viability"][2])


@pytest.mark.parametrize("kp_s", [1e4, 2e4])
def test_integrating_from_the_measured_state_diverges_behind_a_stiff_servo(kp_s):
    """Why the controller has no ``integration: measured`` (JVRC-1 fell 0.27 s after start).

    Holding the joint still (target 0, the bound far): with q* = q + qd dt + qdd dt^2/2 and
    qd* = qd the servo's damping kd (qd* - qd) vanishes and its stiffness pushes along the
    measured velocity (kp dt qd), so encoder noise grows. Measured: peak |q| 54 rad (kp 1e4)
    and a divergence within 1.4 s (kp 2e4), against 3e-5 rad from the reference.
    """
    damper = VelocityDamper(H_D)
    runs = [simulate(damper, duration=2.0, kp_s=kp_s, kd_s=kp_s / 50, target=0.0,
                     from_measured=m) for m in (False, True)]
    reference, measured = (float(np.abs(r[:, 0]).max()) for r in runs)
    print(f"kp {kp_s:g}: peak |q| reference {reference:.2e} rad, measured {measured:.3g} rad")
    assert reference < 1e-3
    assert measured > 1.0


RAMP_AT, RAMP_TO, RAMP_RATE = 2.0, Q_MAX - 0.03, 0.1  # the bound moves 3 cm into the state


@pytest.mark.parametrize("seed", [0, 1])
def test_adaptive_gains_follow_a_bound_moving_into_the_state(seed):
    """Resting on the bound (the task pushes beyond it), the bound moves 3 cm in at 0.1 m/s.

    The ramp start is a bound event: the gains are re-latched from the state after it (h ~ 0,
    hd = -0.1), at the sampling limit, so the joint is pushed along with the bound. Measured
    (seeds 0-1): adaptive stays 0.1-0.15 mrad inside (with the gains latched at rest, as
    before bound events re-latched: 4.1 mrad behind), damper 0.3-0.5 mrad inside; RMS true qdd
    after the ramp ends 0.13 rad/s^2 (adaptive, gains relaxed at the ramp's end) against 2.3-2.6
    (damper).
    """
    events = [(RAMP_AT, RAMP_TO, RAMP_RATE)]
    ramp_end = RAMP_AT + 0.03 / RAMP_RATE
    results = {}
    for name, make in (("adaptive", lambda: AdaptiveGains(H_D)),
                       ("damper", lambda: VelocityDamper(H_D))):
        form = make()
        q, qd, acc, active, b = simulate(form, seed, duration=4.0, bound_events=events).T
        t = np.arange(q.size) * DT_SIM
        lag = float((q - b)[t >= RAMP_AT].max())  # > 0: the joint is behind (past) the bound
        after = (t > ramp_end + 0.2) & active.astype(bool)
        rms_after = float(np.sqrt(np.mean(acc[after] ** 2)))
        results[name] = lag, rms_after, form
        print(f"{name:9s} lag {1e3 * lag:.3f} mrad, RMS qdd after the ramp {rms_after:.2f} "
              f"rad/s^2, final gap {1e3 * (b - q)[-500:].mean():.3f} mrad")
    lag_a, rms_a, form = results["adaptive"]
    assert lag_a < 1e-3  # tracked within 1 mm (rad) while it moves
    assert np.all(b[-1] - q[-500:] > -3 * NOISE)  # and held once it stopped
    assert form.gains[1][0] < 20.0  # relaxed at the ramp's end (1/dt-limited Kv: 258 1/s)
    assert rms_a < 0.5 * results["damper"][1]


class Recorded:
    """A formulation whose rows' lower bounds (the deceleration asked) are recorded."""

    def __init__(self, form):
        self.form, self.asked = form, []

    def rows(self, c, dt):
        out = self.form.rows(c, dt)
        self.asked.append(out.lower[0] if out.active[0] else -np.inf)
        return out


def test_a_fast_approach_on_a_weak_actuator_stops_within_the_budget():
    """A task aiming 1 rad beyond the bound (P 100, D 20) drives the joint at about 3.9 rad/s
    towards it; the actuator gives at most 40 rad/s^2. With the robot's figure in the rows,
    the row activates where eq. 27 asks 40 (about 0.38 rad away, not at h_d = 0.1), asks at
    most that (measured 40.3: the nonlinear gains grow after the latch) and the joint stops
    at the bound (0.03 mrad, the encoder's quantization). Without it, eq. 27 at h_d asks
    about 1100 rad/s^2, the actuator saturates and the joint goes 0.24 rad past the bound."""
    a_robot, drive = 40.0, {"P": 100.0, "D": 20.0, "target": Q_MAX + 1.0}
    budget = Recorded(AdaptiveGains(H_D))
    q, *_ = simulate(budget, 0, a_robot=a_robot, **drive).T
    blind = Recorded(AdaptiveGains(H_D))
    q_blind, *_ = simulate(_blind(blind), 0, a_robot=a_robot, **drive).T
    asked, asked_blind = max(budget.asked), max(blind.asked)
    viol, viol_blind = float((q - Q_MAX).max()), float((q_blind - Q_MAX).max())
    print(f"budget: asked {asked:.1f}, violation {1e3 * viol:.2f} mrad; without: asked "
          f"{asked_blind:.1f}, violation {1e3 * viol_blind:.1f} mrad")
    assert asked <= 1.05 * a_robot and viol < RES  # within the encoder's resolution
    assert asked_blind > 10 * a_robot and viol_blind > 0.1


def _blind(recorded):
    """The same formulation, not told the robot's figure (rows' a_max removed)."""
    class Blind:
        def rows(self, c, dt):
            return recorded.rows(dataclasses.replace(c, a_max=None), dt)
    return Blind()

