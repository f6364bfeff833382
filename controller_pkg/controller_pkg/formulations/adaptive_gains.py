"""Adaptive gains (Djeha, Tanguy, Kheddar 2020, eqs. 22-30), with moving bounds and a budget."""

from collections.abc import Mapping

import numpy as np

from controller_pkg.constraints.constraint import (
    ConstraintGeometry,
    ConstraintKind,
    ConstraintRows,
)
from controller_pkg.constraints.validation import check_keys, get_float
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.formulations.formulation import (
    Formulation,
    FormulationRows,
    idle_rows,
    velocity_rows,
)
from controller_pkg.formulations.odi_rows import adaptive_cycle, entry_rows, eq27_gains


def activation_gains(
    h0: np.ndarray, hd0: np.ndarray, h_d: float, xi: float, rate_min: float,
    rate_max: float = np.inf, a_max=np.inf, factors=(1.0, 1.0),
) -> tuple[np.ndarray, np.ndarray]:
    r"""Gains (Kp, Kv) latched at activation from the state (h0, hd0), eq. 27, within a budget.

    The gains are parametrised by the slope of the fast eigenvector, :math:`\lambda_2 = -r`:

    .. math:: K_v = \frac{2 r}{1 + s}, \quad K_p = (K_v / 2\xi)^2 = r^2 \frac{1 - s}{1 + s},
        \quad s = \sqrt{1 - \xi^{-2}}

    (the ODE's poles are -r and -r (1 - s) / (1 + s)). The slope is set to the activation
    state's, :math:`r = \mathrm{clip}(-\dot h_0 / h_0,\ r_{min},\ r_{max})`, which is exactly
    eq. 27 whenever the approach is faster than ``rate_min`` (hd0/h0 <= -rate_min). Otherwise
    (slow approach, rest or moving away: hd0/h0 > -rate_min) eq. 27 would give gains near 0 or
    negative; the paper's viability condition is the inequality hd0/h0 >= lambda_2, and with
    lambda_2 = -rate_min it still holds, so the ODE solution from the activation state stays
    >= 0 (for hd0 >= 0: y(t) >= h0 exp(lambda_2 t) > 0).

    ``rate_max`` (1/dt in the controller) is the sampling limit: a pole faster than the control
    rate is not realisable by a sampled loop (the velocity damper's Kv = 1/dt sits at the same
    limit). Where h0 is within one ``1/rate_max`` of travel of the bound (|h0| <= |hd0| /
    rate_max: e.g. a state resting on a bound that starts to move into it), the state is on the
    bound and r = rate_max.

    When the bound is violated beyond that (h0 < -|hd0| / rate_max, e.g. a bound moved past
    the state, the paper's Fig. 6), the slope is meaningless; the gains are those of an
    activation at the margin with the same approach speed, r = max(max(-hd0, 0) / h_d,
    rate_min): never larger than any regular activation at that speed would give, so the row
    drives h back towards 0 from below.

    **Budget.** The deceleration the row asks at the latch state, with the factors
    :math:`f_p, f_v` the nonlinear gains (eqs. 28-29) apply there, is

    .. math:: a(r) = -f_v K_v \dot h_0 - f_p K_p h_0
        = \frac{2 f_v (-\dot h_0)\, r - f_p (1 - s) h_0\, r^2}{1 + s}

    (at eq. 27's slope with f = 1: :math:`\dot h_0^2 / h_0`, twice the least constant
    deceleration that stops within h0). It grows with r up to
    :math:`r^* = f_v |\dot h_0| / (f_p (1 - s) h_0)` (2.2 times eq. 27's slope for equal
    factors; for h0 <= 0 without end), so when the rule above asks more than ``a_max``, r is
    lowered to the smallest root of
    :math:`a(r) = a_{max}`,

    .. math:: r = \frac{2 C}{B + \sqrt{B^2 - 4 A C}}, \quad A = f_p (1 - s) h_0,\;
        B = -2 f_v \dot h_0,\; C = a_{max} (1 + s)

    (the form that holds for h0 of either sign): the gentlest gains that still ask the whole
    budget. The price is an overshoot: from (h0, hd0) no deceleration within a_max stops
    before :math:`\dot h_0^2 / (2 a_{max}) - h_0` past the bound, and since the ODE's
    deceleration is largest at the latch and decreases after it, the row goes further. From
    h0 = 0 (a re-latch on the bound; f = 1) the ODE solution's minimum is

    .. math:: h_{min} = -\frac{4 \rho^{\rho / (1 - \rho)}}{1 + s}\,
        \frac{\dot h_0^2}{2 a_{max}}, \quad \rho = \frac{1 - s}{1 + s}

    1.56 times the constant-deceleration figure at xi = 1.2 (4/e at xi = 1). The budget wins
    over ``rate_min``: a row that cannot be given the slow gains' deceleration is not asked it.

    Args:
        h0: h at activation, shape (k,).
        hd0: hd at activation, shape (k,).
        h_d: activation margin in the geometry's unit, > 0.
        xi: damping coefficient, >= 1.
        rate_min: smallest |lambda_2| in [1/s], > 0 (the budget may go below it).
        rate_max: largest |lambda_2| in [1/s], >= rate_min (default: no limit).
        a_max: deceleration budget in [unit/s^2], > 0, scalar or shape (k,) (inf: none).
        factors: (f_p, f_v), the nonlinear gains' factors at the latch state, >= 1, scalars
            or shape (k,).

    Returns:
        (Kp in [1/s^2], Kv in [1/s]), each of shape (k,).
    """
    rows = [np.asarray(x, dtype=float) for x in np.broadcast_arrays(
        h0, hd0, a_max, *factors)]
    kp, kv = eq27_gains(*(x.ravel() for x in rows[:2]), h_d, xi, rate_min, rate_max,
                        *(x.ravel() for x in rows[2:]))
    return kp.reshape(rows[0].shape), kv.reshape(rows[0].shape)


def entry_gains(v: np.ndarray, h_d: float, rate_min: float, rate_max: float = np.inf,
                a_max=np.inf) -> tuple[np.ndarray, np.ndarray]:
    r"""Gains (Kp, Kv) of a binding entry at approach speed ``v`` = -hd > 0: a double pole.

    .. math:: K_p = r^2, \quad K_v = 2 r, \quad
        r = \min(\mathrm{clip}(v / h_d,\ r_{min},\ r_{max}),\ 2 a_{max} / v)

    (:class:`AdaptiveGains`, "Binding entry": r is eq. 27's slope at the margin for this
    approach, the budget's bound keeps the ask along the entry's solution within a_max).

    Args:
        v: approach speed, > 0, shape (k,).
        h_d: activation margin, > 0.
        rate_min: smallest r in [1/s] (the budget may go below it).
        rate_max: largest r in [1/s] (1/dt: the sampling limit).
        a_max: deceleration budget in [unit/s^2], > 0, scalar or shape (k,) (inf: none).

    Returns:
        (Kp in [1/s^2], Kv in [1/s]), each of shape (k,).
    """
    v, a_max = (np.asarray(x, dtype=float) for x in np.broadcast_arrays(v, a_max))
    kp, kv = entry_rows(v.ravel(), h_d, rate_min, rate_max, a_max.ravel())
    return kp.reshape(v.shape), kv.reshape(v.shape)


#: The activation rules (class docstring): the geometry's own, the binding entry, or the
#: paper's margin alone.
ACTIVATIONS = ("auto", "binding", "margin")


def _checked_activation(activation, where: str) -> str:
    if activation not in ACTIVATIONS:
        raise ConstraintDefinitionError(f"{where}.activation",
                                        f"must be one of {ACTIVATIONS}, got {activation!r}")
    return activation


def bound_events(bound: np.ndarray, rate: np.ndarray, last_bound: np.ndarray,
                 last_rate: np.ndarray, dt: float) -> np.ndarray:
    """Rows whose bound changed its motion since the last cycle: a step, or a new rate.

    A ramp started, stopped or changed speed (``rate`` differs), or the bound jumped by more
    than its ramp explains (a step command, rate 0), shape (m,) bool.
    """
    expected = last_bound + last_rate * dt
    slack = 1e-9 * (1.0 + np.abs(bound)) + np.abs(last_rate) * dt  # a ramp's clamped last step
    return (rate != last_rate) | (np.abs(bound - expected) > slack)


def _kept(values: np.ndarray) -> np.ndarray:
    """``values`` to compare with next cycle: itself when it cannot change, else a copy.

    A read-only array that owns its data is what a constant :class:`Bound` hands every cycle.
    """
    return values if not values.flags.writeable and values.base is None else values.copy()


class AdaptiveGains(Formulation):
    r"""The paper's formulation: a 2nd-order ODI with gains adapted at activation.

    A POSITION row activates when ``h <= h_d`` (the paper's rule, ``activation: margin``),
    or (``activation: binding``) above the margin where its bound starts binding (below);
    ``activation: auto`` takes the rule its geometry declares (below, "The rule per
    geometry"); its gains (Kp, Kv) are computed then, by :func:`activation_gains` (eq. 27)
    or :func:`entry_gains`, and kept while the row stays active. While active, the
    nonlinear gains of eqs. 28-29 apply (depth clipped at 0 above the margin):

    .. math:: J \dot v \geq -K_v [1 + \varphi_v (h_d - h)]\, \dot h
        - K_p [1 + \varphi_p (h_d - h)]\, h - \text{drift}

    **Binding entry (a continuous onset).** Eq. 27 puts the activation state on
    the fast eigenvector (:math:`\lambda_2 = \dot h_0 / h_0`), so the ODI asks at once the ODE
    solution's acceleration there, :math:`\lambda_2^2 h_0 = \dot h_0^2 / h_0`. A free motion
    that would cross the bound has :math:`\ddot h < \dot h^2 / h` all along (its ratio
    hd/h falls: :math:`\frac{d}{dt}(\dot h / h) = (h \ddot h - \dot h^2) / h^2 < 0`), so
    latching eq. 27 at the state, at h_d or anywhere, steps the row's demanded acceleration
    from the free motion's to :math:`\dot h_0^2 / h_0` in one cycle (1-20 units/s^2 on the
    campaign's fast approaches: most of their high-frequency chattering). The step is not
    needed for viability. A row approaching at speed :math:`v = -\dot h > 0` from above the
    margin instead enters with the critically damped gains (eq. 26 with xi = 1, the paper's
    double pole, :func:`entry_gains`)

    .. math:: K_p = r^2, \quad K_v = 2 r, \quad
        r = \mathrm{clip}(v / h_d,\ r_{min},\ 1/dt) \ (\text{within the budget, below})

    whose eigenvector, slope -r, is the paper's :math:`\mu_2` for this approach at the margin
    (the line eq. 27 puts the state on at h_d). They ask nothing above the height where
    their ODI's bound crosses 0, :math:`-K_v \dot h - K_p h \geq 0 \iff h \leq h_c = 2 v / r`
    (2 h_d for approaches faster than rate_min h_d; below h_d, hence the paper's activation
    at h_d, for approaches slower than rate_min h_d / 2), so the row enters the QP at the first
    cycle they ask a deceleration and latches them. What it guarantees:

    - viable: the entry slope is :math:`\dot h / h = -r/2 \geq \lambda = -r` (the paper's
      condition for xi = 1), so the ODE solution from it stays >= 0;
    - continuous: the demand starts at 0 (the free motion's own deceleration, if any, is
      kept: the row binds only where it asks more) and along the solution from the entry at
      speed v, :math:`y = (v/r)(2 + \tau) e^{-\tau}` (:math:`\tau = r t`), it is
      :math:`\ddot y = r v\, \tau e^{-\tau}`: a smooth rise to :math:`r v / e` at
      :math:`\tau = 1` (y = 1.10 h_d; :math:`0.37\, v^2 / h_d`, against :math:`v^2 / h_d`
      asked at once by eq. 27 at the margin) and a decay;
    - the paper's convergence: the solution joins the paper's trajectory's slope (at h_d it
      is -0.68 r) and converges at the paper's rate r (with the double pole's factor
      2 + tau): coasting, it reaches h_d / 40 after 6.0 / r from the entry against
      4.7 / r for eq. 27 at the margin (from 2 h_d on, coasting to it);
    - the budget: :math:`r \leq 2 a_{max} / v` keeps the solution's ask within
      :math:`2 a_{max} / e = 0.74\, a_{max}` and puts h_c at or above the early activation's
      height :math:`v^2 / a_{max}` (below), so a budget-limited row enters first.

    Why not eq. 27's gains at the margin (poles -r and -r (1-s)/(1+s), the previous opt-in
    rule; they ask nothing above :math:`2 h_d / (1 - s)` = 4.47 h_d at xi 1.2): the entry
    state then lies in their viable region off :math:`\mu_2`, so the solution converges on
    the slow pole -r (1-s)/(1+s) = -0.29 r (G1 and Talos, ``tests/robots``: the driven rows
    2.9 mm and 8-15 mrad from their bound after 3 s, where the paper's rule gets within
    0.4 mm and 1.1 mrad, the double pole within 0.02 mm and 0.1 mrad). Re-latching eq. 27
    where such a row crosses h_d does not help: the state there is near the slow eigenvector
    (slope about -0.29 r), so eq. 27's fast pole from it is that same 0.29 r (the demand is
    continuous there exactly because the state is on an eigenvector: with x the state's
    slope over -r, the step is :math:`r^2 h_d (x - 1)(x - \rho)`,
    :math:`\rho = (1-s)/(1+s)`); and at a fixed xi the demand at a state is a concave
    parabola in r through the current gains, whose other root is softer: no stiffer re-latch
    keeps it continuous. The rate has to be chosen at the entry: among the gains whose slow
    eigenvector is :math:`\mu_2` (slow pole -r, :math:`\xi_e \geq 1`), the entry height
    :math:`h_d (1 + \rho_e)` is highest, the onset longest, at :math:`\xi_e = 1`.

    A row that reaches h_d without entering (at rest, receding, approaching slower than
    rate_min h_d / 2, or first seen inside the margin) activates there by eq. 27, as in the
    paper. The departures from the paper: the activation height grows with the approach speed
    (h_d, up to 2 h_d), an entered row stays active while h <= its entry height (a
    hysteresis: a hand hovering at the margin does not toggle the row), and an entered row's
    stiffness at rest is the double pole's, :math:`r^2` and 2 r, where eq. 27 latches
    :math:`\rho r^2` and :math:`2 r / (1 + s)` for the same approach (3.5 and 1.55 times at
    xi 1.2).

    **The rule per geometry (``activation: auto``, the controller configuration's
    default).** Binding rows converge onto their bound, and a bound that then moves into
    them, or a state that sways about where the QP holds it, crosses it. Each geometry
    therefore declares the rule that suits it (``ConstraintGeometry.activation``, given by
    :meth:`suit` when the constraint is built): the CoM polygons (``com_polygon`` and the
    default ``balance``) keep the paper's margin, every other geometry (joints, distances,
    boxes, fields of view) takes the binding entry, whose state the robot holds still once
    stopped. Why, measured before the default joint-limit rows and base task: on the seed-0
    campaign (30 x 4 s, ``--activation binding``: every drawn adaptive row; balance kept
    the margin), with the bound-event latch below, the binding entry met the chattering
    targets (HF adaptive / damper 0.077, against 0.155 with the paper's rule; / eq. 21
    0.064, / Del Prete 0.041) with 0 falls and 0 unhandled QP failures, but the CoM
    polygons failed the 2 mm violation target (shrinking 3.3 mm, sliding 2.0 mm; 0.22 and
    0.51 with the paper's rule): the reaching robot's CoM sways 2-3 mm about
    where the QP holds it, at about 3 Hz, with either rule (true h over the 0.6 s before the
    ramps spans 0.3-12 mm), and after the ramps' start the rows' mean h is 0.1-0.9 mm with
    the binding entry's double pole, 1.4-2.5 mm with eq. 27's slow pole, so the sway crosses
    the edge by up to 3.3 mm against 1.1. Joints resting on a bound ramped at 0.16-0.27 rad/s
    lag 0.45-2.6 mrad (0 with the paper's rule), all of it the loop's latency (0 mrad beyond
    it, :mod:`controller_pkg.campaign.run_score`); the paper's rule passes there because its
    rows have not yet reached their bound when the ramp starts. Binding on every row but
    the CoM polygons' met every target of the campaign (HF 0.077 / 0.060 / 0.034, largest
    violation 1.34 mm / 2.6 mrad) but the joints' raw moving-bound lag, 2.6 mrad, all of it
    the loop's latency. With the default joint-limit rows and base task (seed 0, README
    "Activation rules"), the paper's rule everywhere gave HF 0.178 / 0.142 / 0.059 and 2
    falls, the rule per geometry (``auto``) 0.110 / 0.129 / 0.044, 1 fall (a frame target
    beyond a shoulder limit, every formulation falls), largest violation 1.12 mm / 2.58
    mrad. G1 and Talos reach their bounds (``tests/robots``);
    ``hand_into_torso`` is the same run with either rule: the hand slows below the entry
    speed. The class's own default is the paper's rule (``AdaptiveGains(h_d)`` is eqs.
    22-30); a configuration's (:meth:`from_config`) is ``auto``.

    **Moving bounds.** Every position geometry's rows carry the bound's motion: with
    h = s (x - b(t)), hd = s (J v - b-dot) and the drift -s b-ddot (0 along a ramp, whose kinks
    are bound events), so the ODI :math:`\ddot h + K_v \dot h + K_p h \geq 0` is the paper's
    on the moving bound, its rate fed forward (``ConstraintRows.bound_hd`` = -s b-dot is hd of
    a state at rest, tested for every geometry). A bound event (a ramp that starts, stops or
    changes rate, or a step: :func:`bound_events`) changes hd (or h) at once, so the state no
    longer lies where the gains were latched: the activation state of eq. 27 is the state
    right after the event, and the gains are re-latched from it (within the budget, below),
    reading the approach as

    .. math:: \dot h_0 = \min(\dot h,\ -s\, \dot b)

    the approach the bound imposes on a state at rest, unless the estimate says the state
    approaches faster. A velocity estimate that reads a resting state as receding (CoM
    estimates move by 20-50 mm/s from cycle to cycle, as much as a polygon edge's rate) then
    cannot latch rate_min's gentle gains for a bound moving in, which left it behind. What
    this guarantees: for a true hd >= -s b-dot (the state is not receding faster than the bound
    approaches) the latched slope is at least eq. 27's for the true state, so the viability
    condition :math:`\dot h_0 / h_0 \geq \lambda_2` holds for it, and the deceleration the
    gains ask of the true state is at most what they ask of the latched one, within a_max.
    A state resting on a bound that starts moving into it at rate r has h0 ~ 0, hd0 = -r:
    the slope is at the sampling limit (lambda_2 = -1/dt, or what the budget allows); when
    the ramp stops, hd0 = min(hd, 0) and the gains relax back to rate_min's. A bound that
    steps past the state (h0 < 0) gets the violated-start gains (Fig. 6). No feedback removes
    the loop's latency: a command acts ``actuation_delay`` periods after the state it answers,
    over one period, so a state at rest on a bound ramped at r is left about r (delay + 1) dt
    behind (0.27 rad/s, 2 periods: 4 mrad) by any controller that does not know the ramp in
    advance (:mod:`controller_pkg.campaign.run_score` scores the lag beyond it too).

    **Caught up with a moving bound.** The gains re-latched at a bound event that moves the
    bound into the state (hd0 < 0) are those of that approach: their slope -hd0/h0 is what
    brings the state to the bound's speed within h0 (stiff: the state must reach the bound's
    rate within the lag the 1 mm target allows). Once the row's hd reaches 0 the state has
    caught up and moves with the bound; the approach's stiffness is then only stiffness
    against the measurement noise, so the row re-latches once, from that state (h, hd >= 0),
    where eq. 27's viability condition holds for lambda_2 = -rate_min: the ODE solution from
    it stays >= 0 with the gentlest gains (:func:`activation_gains`: r = rate_min), hd's
    -delta-dot and the drift's -delta-ddot feeding the bound's motion forward. One re-latch
    per bound event, so hd's noise about 0 does not re-latch again. hd is the row's estimate:
    on CoM rows (the estimate moves by 20-50 mm/s from cycle to cycle, as much as the edges'
    rates) the first sample with hd >= 0 comes a few cycles after the event, and the gentle
    gains then follow the edge with less noise amplification than the stiff ones did: on
    CoM rows stiffer gains excite the sway above (seed 0's shrinking polygons, paper's rule:
    largest lag 0.10, 0.22, 0.00 mm; with the catch-up held off until hd averaged over the
    latched pole's time constant reached 0: 2.1, 1.4, 1.6 mm; until three time constants of
    that pole had passed: 1.0, 2.6, 0.6 mm). Regular activations keep eq. 27's gains while
    active, as in the paper: re-latching them gently once stopped at the bound let a task
    pushing into it through (collision_frame runs: 1.4-1.8 mm violation instead of 0.3, for
    0-20 % less HF chattering).

    **Deceleration budget (compatibility at activation).** At eq. 27's gains the row asks for
    a deceleration hd0^2 / h0 at activation (decreasing after it, :func:`activation_gains`);
    a fast approach, or a re-latch near the bound while approaching (h0 ~ 0), asks for more
    than the robot can give: the QP then trades the row against its torque limits and the
    other rows, the joint is stopped hard, or the CoM is asked what the ZMP cannot give and
    the robot falls. So every latch (activation or bound event) keeps within the row's budget

    .. math:: a_{max} = \min(a_{max}^{robot}, a_{max}^{user})

    the robot's figure coming with the rows (``ConstraintRows.a_max``, from the torque
    limits, the joint-space inertia and, for CoM rows, the ZMP's room in the support polygon:
    :mod:`controller_pkg.constraints.acceleration_capacity`), the ``a_max`` parameter an
    override that may only lower it. Two rules keep it:

    - activate early: a row approaching from above the margin activates when
      :math:`\dot h^2 \geq a_{max} h`, the first cycle at which waiting longer would ask for
      more than a_max (no gains at h0 = h_d do better: for lambda_2 < hd0/h0 the deceleration
      at activation is at least hd0^2 / h0 until r > r0 (1 + s) / (1 - s); for lambda_2 >
      hd0/h0 the ODE solution crosses 0); eq. 27 at that state asks exactly a_max, with a
      gentler slope |lambda_2| = a_max / |hd0|. Such a row stays active while h <= its
      activation height. (With the binding entry, the entry gains' budget puts h_c at or
      above hd^2 / a_max: the entry fires first, :func:`entry_gains`);
    - latch within the budget: where the latch state is already too close for eq. 27 (a
      bound event at h0 ~ 0 approaching, an approach faster than the early rule could see),
      the gains are lowered to the gentlest that ask a_max, and the row overshoots the bound
      by about :math:`1.56\,(\dot h_0^2 / (2 a_{max}) - h_0)` instead of asking the robot for
      what it does not have (:func:`activation_gains`).

    VELOCITY rows use eq. 23 with this formulation's gamma, always active:
    :math:`J \dot v \geq -\gamma h - \text{drift}`.

    Args:
        h_d: activation margin (safety margin) in the geometry's unit, > 0.
        xi: damping coefficient, >= 1 (paper: 1.2).
        phi_p: spring density in [1/unit], >= 0; default 0.5 / h_d (paper IV-A).
        phi_v: damper density in [1/unit], >= 0; default 0.5 / h_d.
        gamma: velocity-constraint gain in [1/s], > 0 (paper IV-C: 10).
        rate_min: smallest slope |lambda_2| in [1/s], > 0 (see :func:`activation_gains`).
            It sets how fast a row activated at rest converges to its bound (slowest pole
            about 0.29 rate_min for xi = 1.2): 5 1/s reaches a bound 0.1 rad away in about
            2 s in closed loop on JVRC-1, where 1 1/s left it halfway after 3 s.
        a_max: deceleration budget of every row in [unit/s^2], > 0, an override of the
            robot's figure that may only lower it (inf: the robot's figure alone).
        activation: ``"margin"`` (default: the paper's h <= h_d, with the budget's early
            activation), ``"binding"`` (the binding entry first) or ``"auto"`` (the rule
            of the geometry given to :meth:`suit`; the generic geometry's, binding, until
            then).
    """

    formulation_name = "adaptive_gains"
    reads_achievable_deceleration = True

    def __init__(
        self, h_d: float, *, xi: float = 1.2, phi_p: float | None = None,
        phi_v: float | None = None, gamma: float = 10.0, rate_min: float = 5.0,
        a_max: float = np.inf, activation: str = "margin",
    ):
        for field, value, ok, rng in (
            ("h_d", h_d, np.isfinite(h_d) and h_d > 0.0, "> 0"),
            ("xi", xi, np.isfinite(xi) and xi >= 1.0, ">= 1"),
            ("gamma", gamma, np.isfinite(gamma) and gamma > 0.0, "> 0 [1/s]"),
            ("rate_min", rate_min, np.isfinite(rate_min) and rate_min > 0.0, "> 0 [1/s]"),
            ("a_max", a_max, a_max > 0.0, "> 0 [unit/s^2] (inf: no budget)"),
        ):
            if not ok:
                raise ConstraintDefinitionError(f"adaptive_gains.{field}", f"must be {rng}, "
                                                f"got {value}")
        self.activation = _checked_activation(activation, "adaptive_gains")
        # auto: the generic geometry's rule until suit() gives this constraint's
        self.binding_entry = (ConstraintGeometry.activation if activation == "auto"
                              else activation) == "binding"
        phi_p = 0.5 / h_d if phi_p is None else phi_p
        phi_v = 0.5 / h_d if phi_v is None else phi_v
        for field, value in (("phi_p", phi_p), ("phi_v", phi_v)):
            if not (np.isfinite(value) and value >= 0.0):
                raise ConstraintDefinitionError(
                    f"adaptive_gains.{field}", f"must be >= 0 [1/unit], got {value}"
                )
        self.h_d, self.xi, self.phi_p, self.phi_v = float(h_d), float(xi), phi_p, phi_v
        self.gamma, self.rate_min, self.a_max = float(gamma), float(rate_min), float(a_max)
        self.reset()

    @classmethod
    def from_config(cls, cfg: Mapping, name: str = "adaptive_gains") -> "AdaptiveGains":
        """Build from ``{h_d, xi?, phi_p?, phi_v?, gamma?, rate_min?, a_max?, activation?}``.

        ``activation`` defaults to ``auto`` here (the geometry's rule), where the class's
        own default is the paper's ``margin``.
        """
        check_keys(cfg, ("h_d", "xi", "phi_p", "phi_v", "gamma", "rate_min", "a_max",
                         "activation"), name)
        h_d = get_float(cfg, "h_d", name, low=0.0, low_open=True)
        activation = _checked_activation(cfg.get("activation", "auto"), name)
        return cls(
            h_d,
            xi=get_float(cfg, "xi", name, 1.2, low=1.0),
            phi_p=get_float(cfg, "phi_p", name, None, low=0.0),
            phi_v=get_float(cfg, "phi_v", name, None, low=0.0),
            gamma=get_float(cfg, "gamma", name, 10.0, low=0.0, low_open=True),
            rate_min=get_float(cfg, "rate_min", name, 5.0, low=0.0, low_open=True),
            a_max=get_float(cfg, "a_max", name, np.inf, low=0.0, low_open=True),
            activation=activation,
        )

    def reset(self) -> None:
        """Deactivate every row (gains are recomputed at the next activation)."""
        self._resize(0)

    def suit(self, geometry: ConstraintGeometry) -> None:
        """``activation: auto`` takes the rule ``geometry`` declares (its ``activation``)."""
        if self.activation == "auto":
            rule = _checked_activation(geometry.activation, f"{geometry.name} (geometry)")
            self.binding_entry = rule == "binding"

    def _resize(self, m: int) -> None:
        # the latched arrays, written in place by the cycle's kernel (uint8 views of bools)
        self._active = np.zeros(m, dtype=bool)
        self._kp0, self._kv0 = np.zeros(m), np.zeros(m)
        self._h_on = np.full(m, self.h_d)  # height below which an active row stays active
        self._approach = np.zeros(m, dtype=bool)  # re-latched by a bound moving into the state
        self._depth, self._status = np.zeros(m), np.zeros(m, dtype=np.uint8)
        self._latched = (self._active.view(np.uint8), self._kp0, self._kv0, self._h_on,
                         self._approach.view(np.uint8), self._depth, self._status)
        self._bound, self._bound_rate = None, None

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """The latched activation gains (Kp, Kv) per row (0 where inactive)."""
        return self._kp0.copy(), self._kv0.copy()

    def rows(self, c: ConstraintRows, dt: float) -> FormulationRows:
        """QP rows for ``c``; ``dt`` is the control period in [s] (the sampling limit)."""
        if c.kind is ConstraintKind.VELOCITY:
            return velocity_rows(c, self.gamma)
        m = c.h.size
        if self._active.size != m:
            self._resize(m)
        h, hd = c.h, c.hd
        if self._bound is None or (c.bound is self._bound and c.bound_rate is self._bound_rate):
            moved = None  # a constant bound's shared arrays: no event
        else:
            moved = bound_events(c.bound, c.bound_rate, self._bound, self._bound_rate, dt)
        self._bound, self._bound_rate = _kept(c.bound), _kept(c.bound_rate)
        # a bound event latches at least the approach the bound imposes (class docstring)
        hd0 = hd if moved is None or not moved.any() else np.where(
            moved, np.minimum(hd, c.bound_hd), hd)
        *_, odi = adaptive_cycle(
            self.h_d, self.phi_p, self.phi_v, self.a_max, self.xi, self.rate_min, 1.0 / dt,
            self.binding_entry, h, hd, hd0, c.drift, c.a_max,
            None if moved is None else moved.view(np.uint8), *self._latched)
        if odi is None:  # far from the bounds (the cycle reset the rows)
            return idle_rows(m)
        kp, kv, lower = odi
        return FormulationRows(active=self._active.copy(), lower=lower, kp=kp, kv=kv)
