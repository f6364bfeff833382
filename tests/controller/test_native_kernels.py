"""The native (Cython) kernels against the NumPy formulas they implement, written here as the spec.

The pair cycle (``collision/pair_cycle.pyx``) is checked by tests/controller/
test_constraint_geometries.py: finite differences of the rate and the drift, and Pinocchio's
joint Jacobians for the row. Here: the ODI rows of latched gains (``formulations/odi_rows.pyx``),
equal to the last bit to the element-wise NumPy expression (the same operations in the same
order; the build turns off fused multiply-adds).
"""

import numpy as np
import pytest

from controller_pkg.formulations import activation_gains, entry_gains
from controller_pkg.formulations.odi_rows import (
    MARGIN,
    NEW,
    adaptive_cycle,
    damper_rows,
    delprete_bounds,
    nonlinear_odi_rows,
    viability_rows,
)


def spec(kp0, kv0, phi_p, phi_v, depth, h, hd, drift, active):
    """Eqs. 28-29 on latched gains, in NumPy (what AdaptiveGains.rows computed before)."""
    kp = kp0 * (1.0 + phi_p * depth)
    kv = kv0 * (1.0 + phi_v * depth)
    lower = -kv * hd - kp * h - drift
    lower[~active] = -np.inf
    return kp, kv, lower


def random_rows(rng, m):
    h = rng.uniform(-0.02, 0.1, m)
    return (rng.uniform(0, 400, m), rng.uniform(0, 40, m), 12.5, 7.0,
            np.maximum(0.04 - h, 0.0), h, rng.normal(0, 0.3, m), rng.normal(0, 2, m),
            rng.random(m) < 0.6)


def test_odi_rows_equal_the_numpy_formula_bit_for_bit():
    rng = np.random.default_rng(3)
    for m in (1, 2, 7, 32, 100):
        args = random_rows(rng, m)
        got = nonlinear_odi_rows(*args[:-1], args[-1].view(np.uint8))
        for a, b in zip(got, spec(*args), strict=True):
            np.testing.assert_array_equal(a, b)
        assert np.isneginf(got[2][~args[-1]]).all() and np.isfinite(got[2][args[-1]]).all()


def test_odi_rows_read_strided_and_read_only_inputs():
    rng = np.random.default_rng(4)
    kp0, kv0, phi_p, phi_v, depth, h, hd, drift, active = random_rows(rng, 20)
    h2 = np.repeat(h, 2)[::2]  # a strided view
    for a in (kp0, h2, drift):
        a.flags.writeable = False
    got = nonlinear_odi_rows(kp0, kv0, phi_p, phi_v, depth, h2, hd, drift, active.view(np.uint8))
    for a, b in zip(got, spec(kp0, kv0, phi_p, phi_v, depth, h, hd, drift, active), strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.shares_memory(got[0], kp0)  # new arrays: the rows of a cycle are kept


def eq27_spec(h0, hd0, h_d, xi, rate_min, rate_max, a_max, f_p, f_v):
    """activation_gains (eq. 27 within the budget) in NumPy, as it was before its kernel."""
    reach = np.abs(hd0) / rate_max
    regular = h0 > -reach
    h_eff = np.maximum(h0, reach)
    slope = np.where(regular, hd0 / np.where(regular & (h_eff > 0.0), h_eff, 1.0), 0.0)
    r = np.where(regular, np.maximum(-slope, rate_min),
                 np.maximum(np.maximum(-hd0, 0.0) / h_d, rate_min))
    r = np.minimum(r, rate_max)
    s = np.sqrt(1.0 - xi**-2)
    A, B = f_p * (1.0 - s) * h0, -2.0 * f_v * hd0
    over = (B * r - A * r * r) > a_max * (1.0 + s)
    C = np.where(over, a_max, 0.0) * (1.0 + s)
    den = B + np.sqrt(np.maximum(B * B - 4.0 * A * C, 0.0))
    budget = np.divide(2.0 * C, den, out=np.zeros_like(den), where=over & (den > 0.0))
    r = np.where(over, budget, r)
    kv = 2.0 * r / (1.0 + s)
    return (kv / (2.0 * xi)) ** 2, kv


def entry_spec(v, h_d, rate_min, rate_max, a_max):
    """entry_gains (the binding entry's double pole within the budget) in NumPy."""
    r = np.minimum(np.maximum(v / h_d, rate_min), rate_max)
    r = np.minimum(r, np.divide(2.0 * a_max, v))
    return r * r, 2.0 * r


CYCLE = {"h_d": 0.04, "phi_p": 12.5, "phi_v": 7.0, "xi": 1.2, "rate_min": 5.0, "rate_max": 200.0}


def cycle_spec(binding, a_max, h, hd, hd0, drift, row_a_max, moved, active, kp0, kv0, h_on,
               approach):
    """AdaptiveGains' per-cycle rule, latch, reset and rows, in NumPy (its rows() before)."""
    h_d, phi_p, phi_v = CYCLE["h_d"], CYCLE["phi_p"], CYCLE["phi_v"]
    m = h.size
    a = np.broadcast_to(a_max if row_a_max is None else np.minimum(row_a_max, a_max), (m,))
    moved = np.zeros(m, dtype=bool) if moved is None else moved
    margin = (h <= h_d) | (active & (h <= h_on))
    entering = np.zeros(m, dtype=bool)
    idx = np.flatnonzero((hd < 0.0) & ~margin) if binding else np.zeros(0, dtype=int)
    v = -hd[idx]
    budget = np.divide(v * v, a[idx], out=np.full(v.size, np.inf), where=a[idx] > 0.0)
    idx = idx[h[idx] <= np.maximum(2.0 * v / CYCLE["rate_min"], budget)]
    kp_e, kv_e = entry_spec(-hd[idx], h_d, CYCLE["rate_min"], CYCLE["rate_max"], a[idx])
    binds = -kv_e * hd[idx] - kp_e * h[idx] >= 0.0
    idx, kp_e, kv_e = idx[binds], kp_e[binds], kv_e[binds]
    entering[idx] = True
    inside = margin | entering | ((hd < 0.0) & ~margin & (hd * hd >= a * h))
    new = inside & (~active | moved) | inside & approach & (hd >= 0.0) | entering
    out = ~inside
    kp0, kv0, h_on, approach = kp0.copy(), kv0.copy(), h_on.copy(), approach.copy()
    depth = np.maximum(h_d - h, 0.0)
    latch = new & ~entering
    d = depth[latch]
    kp0[latch], kv0[latch] = eq27_spec(h[latch], hd0[latch], h_d, CYCLE["xi"],
                                       CYCLE["rate_min"], CYCLE["rate_max"], a[latch],
                                       1.0 + phi_p * d, 1.0 + phi_v * d)
    kp0[idx], kv0[idx] = kp_e, kv_e
    h_on[new] = np.maximum(h[new], h_d)
    approach[new] = moved[new] & (hd0[new] < 0.0)
    kp0[out], kv0[out], h_on[out], approach[out] = 0.0, 0.0, h_d, False
    rows = spec(kp0, kv0, phi_p, phi_v, depth, h, hd, drift, inside)
    return inside, new, margin, (active & out).sum(), kp0, kv0, h_on, approach, depth, rows


def random_latched(rng, m, h_d):
    h = rng.uniform(-0.02, 3 * h_d, m)
    hd = rng.normal(0, 0.3, m)
    h[rng.random(m) < 0.1] = np.nan  # a broken row: outside, and stays so
    active = rng.random(m) < 0.5
    return (h, hd, rng.normal(0, 2, m), active, np.where(active, rng.uniform(0, 400, m), 0.0),
            np.where(active, rng.uniform(0, 40, m), 0.0),
            np.where(active, rng.uniform(h_d, 2 * h_d, m), h_d), active & (rng.random(m) < 0.5))


@pytest.mark.parametrize("a_max", [np.inf, 3.0])
@pytest.mark.parametrize("with_rows", [False, True])
@pytest.mark.parametrize("with_moved", [False, True])
@pytest.mark.parametrize("binding", [False, True])
def test_adaptive_cycle_is_the_numpy_rule_bit_for_bit(a_max, with_rows, with_moved, binding):
    rng = np.random.default_rng(7)
    c = CYCLE
    for m in (1, 3, 32, 100):
        for _ in range(20):
            h, hd, drift, active, kp0, kv0, h_on, approach = random_latched(rng, m, c["h_d"])
            row_a_max = rng.uniform(0.0, 6.0, m) if with_rows else None
            if with_rows:
                row_a_max[rng.random(m) < 0.1] = np.nan
            moved = rng.random(m) < 0.2 if with_moved else None
            hd0 = np.minimum(hd, rng.normal(0, 0.3, m)) if with_moved else hd
            want = cycle_spec(binding, a_max, h, hd, hd0, drift, row_a_max, moved, active,
                              kp0, kv0, h_on, approach)
            state = [active.copy(), kp0.copy(), kv0.copy(), h_on.copy(), approach.copy(),
                     np.empty(m), np.empty(m, dtype=np.uint8)]
            n_inside, n_new, n_left, rows = adaptive_cycle(
                c["h_d"], c["phi_p"], c["phi_v"], a_max, c["xi"], c["rate_min"], c["rate_max"],
                binding, h, hd, hd0, drift, row_a_max,
                None if moved is None else moved.view(np.uint8), state[0].view(np.uint8),
                *state[1:4], state[4].view(np.uint8), *state[5:])
            inside, new, margin, left, *latched, depth, rows_want = want
            np.testing.assert_array_equal(state[0], inside)
            np.testing.assert_array_equal((state[6] & NEW) > 0, new)
            np.testing.assert_array_equal((state[6] & MARGIN) > 0, margin)
            assert (n_inside, n_new, n_left) == (inside.sum(), new.sum(), left)
            for got, ref in zip(state[1:6], [*latched, depth], strict=True):
                np.testing.assert_array_equal(got, ref)
            if n_inside:
                for got, ref in zip(rows, rows_want, strict=True):
                    np.testing.assert_array_equal(got, ref)
            else:
                assert rows is None  # nothing to emit: the caller's idle rows


def test_activation_gains_are_the_numpy_formula_bit_for_bit():
    """Regular, on-the-bound and violated latch states, with and without a binding budget."""
    rng = np.random.default_rng(9)
    k = 4000
    h0 = np.concatenate([rng.uniform(-0.05, 0.08, k), np.zeros(50), rng.uniform(0, 1e-4, 50)])
    hd0 = rng.normal(0.0, 0.5, h0.size)
    a_max = np.where(rng.random(h0.size) < 0.5, np.inf, rng.uniform(0.1, 10.0, h0.size))
    d = np.maximum(0.04 - h0, 0.0)
    f = (1.0 + 12.5 * d, 1.0 + 7.0 * d)
    for xi in (1.0, 1.2, 3.0):
        got = activation_gains(h0, hd0, 0.04, xi, 5.0, 200.0, a_max, f)
        want = eq27_spec(h0, hd0, 0.04, xi, 5.0, 200.0, a_max, *f)
        for a, b in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)
    kp, kv = activation_gains(0.03, -0.2, 0.04, 1.2, 5.0)  # scalars keep their shape
    assert np.shape(kp) == np.shape(kv) == ()
    v = np.abs(hd0) + 1e-3
    for a, b in zip(entry_gains(v, 0.04, 5.0, 200.0, a_max),
                    entry_spec(v, 0.04, 5.0, 200.0, a_max), strict=True):
        np.testing.assert_array_equal(a, b)


def damper_spec(kp, kv, h_d, always, h, hd, drift):
    """Eq. 19 in NumPy (VelocityDamper.rows before its kernel)."""
    active = np.ones(h.size, dtype=bool) if always else h <= h_d
    lower = np.where(active, -kv * hd - kp * h - drift, -np.inf)
    return active, lower, np.where(active, kp, 0.0), np.where(active, kv, 0.0)


def viability_spec(h_d, dt, h, hd, drift, active, alpha):
    """Eq. 21's switching in NumPy (Viability.rows before its kernel); returns the state too."""
    alpha = alpha.copy()
    inside = h <= h_d
    new = inside & ~active & (hd < 0.0)
    alpha[new] = hd[new] ** 2 / h_d
    active = inside & (active | new)
    alpha[~active] = 0.0
    root = np.sqrt(alpha * np.maximum(h, 0.0))
    lower = np.where(active, -(hd + root) / dt - drift, -np.inf)
    kp = np.where(active & (h > 0.0), root / (dt * np.where(h > 0.0, h, 1.0)), 0.0)
    return (active, lower, kp, np.where(active, 1.0 / dt, 0.0)), alpha


def delprete_spec(h, hd, a, dt):
    """Del Prete's bound in NumPy (delprete_lower_bound before its kernel)."""
    stop = -hd / dt
    q3 = 2.0 / dt**2 * (-h - dt * hd)
    nonzero = h != 0.0
    q2 = np.where(nonzero, hd * hd / (2.0 * np.where(nonzero, h, 1.0)), 0.0)
    slow = np.where(nonzero, np.maximum(q2, stop), 0.0)
    pos = np.where((hd > 0.0) | (q3 < stop), q3, slow)
    b = 2.0 * dt * hd - a * dt**2
    c = hd * hd - 2.0 * a * (h + dt * hd)
    delta = b * b - 4.0 * dt**2 * c
    root = (-b - np.sqrt(np.maximum(delta, 0.0))) / (2.0 * dt**2)
    via = np.minimum(np.where(delta >= 0.0, root, stop), stop)
    return np.maximum(pos, via)


def written_rows(m):
    """(active, lower, kp, kv) filled with garbage, for a kernel to overwrite."""
    return (np.ones(m, dtype=bool), np.full(m, 7.0), np.full(m, 7.0), np.full(m, 7.0))


def views(rows):
    """The kernels' arguments for ``rows``: active as uint8."""
    return rows[0].view(np.uint8), *rows[1:]


def test_peer_formulations_rows_equal_their_numpy_formulas_bit_for_bit():
    rng = np.random.default_rng(11)
    dt, h_d = 0.005, 0.04
    for m in (1, 5, 32, 100):
        for _ in range(20):
            h, hd, drift, active, *_ = random_latched(rng, m, h_d)
            h[rng.random(m) < 0.1] = 0.0  # on the bound: Del Prete's h = 0 branch
            for always in (False, True):
                got = written_rows(m)
                damper_rows(5.0 / dt, 1.0 / dt, h_d, always, h, hd, drift, *views(got))
                for a, b in zip(got, damper_spec(5.0 / dt, 1.0 / dt, h_d, always, h, hd, drift),
                                strict=True):
                    np.testing.assert_array_equal(a, b)
            alpha = np.where(active, rng.uniform(0, 5, m), 0.0)
            want, want_alpha = viability_spec(h_d, dt, h, hd, drift, active, alpha)
            state, got = active.copy(), written_rows(m)
            viability_rows(h_d, dt, h, hd, drift, state.view(np.uint8), alpha, *views(got))
            for a, b in zip(got, want, strict=True):
                np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(state, want[0])
            np.testing.assert_array_equal(alpha, want_alpha)
            np.testing.assert_array_equal(delprete_bounds(h, hd, 2.0, dt),
                                          delprete_spec(h, hd, 2.0, dt))


def test_qp_arrays_are_the_rows_of_the_models_terms():
    """QpBuilder.build's native writes (qp/qp_assembly.pyx) against the rows written out here.

    At a moving state (so that every term is non-zero), tau eliminated: the floating base's
    rows of (1) as the equality, tau's map and bounds, the contacts' rows, the friction rows,
    the constraints' Jacobians and lower bounds (row form) and their fold; the cost against
    H0 + Q^T Q + the joint tasks' diagonal.
    """
    from controller_pkg.constraints import JointPositionBounds
    from controller_pkg.contacts import FootContact
    from controller_pkg.formulations import AdaptiveGains
    from controller_pkg.kinematics import make_kinematics, update_dynamics
    from controller_pkg.qp import ConstraintPair, QpBuilder
    from controller_pkg.qp.qp_builder import FOLDED_BLOCK, QP_INFINITY
    from controller_pkg.robot_model import RobotModel
    from controller_pkg.tasks import FramePositionTask, PostureTask

    robot = RobotModel.jvrc1()
    rng = np.random.default_rng(5)
    q = robot.q_reference.copy()
    q[7:] += 0.05 * rng.standard_normal(robot.n_joints)
    kin = make_kinematics(robot, q, 0.3 * rng.standard_normal(robot.nv))
    update_dynamics(robot, kin)
    tasks = [PostureTask("posture", robot),
             FramePositionTask("hand", robot, "r_wrist", kp=50.0, weight=100.0)]
    contacts = [FootContact("left_foot", robot, "L_ANKLE_P_S"),
                FootContact("right_foot", robot, "R_ANKLE_P_S")]
    limits = ConstraintPair(JointPositionBounds("limits", robot, list(robot.joint_names)),
                            AdaptiveGains(0.5))  # a wide margin: many rows active
    builder = QpBuilder(robot, tasks, contacts, [limits], 0.005, regularization=(1e-4, 0, 1e-5))
    builder.reset(kin)
    builder.tasks[1].set_target([0.3, -0.3, 1.0])
    for k in range(2):  # the second build writes over the first one's arrays
        p = builder.build(kin, 0.005 * k)
    lay, nv, data = builder.layout, robot.nv, kin.data
    fs = lay.force_slice
    crows = [c.evaluate(robot, kin) for c in contacts]
    Jf = np.vstack([r.force_jacobian for r in crows])
    eom = lay.rows("dynamics", inequality=False)
    np.testing.assert_array_equal(p.A[eom, :nv], data.M[:6])
    np.testing.assert_array_equal(p.A[eom, fs], -Jf[:, :6].T)
    np.testing.assert_array_equal(p.b[eom], -data.nle[:6])
    tau = lay.rows("torque")
    np.testing.assert_array_equal(p.C[tau, :nv], data.M[6:])
    np.testing.assert_array_equal(p.C[tau, fs], -Jf[:, 6:].T)
    np.testing.assert_array_equal(p.l[tau], -builder.tau_max - data.nle[6:])
    np.testing.assert_array_equal(p.u[tau], builder.tau_max - data.nle[6:])
    f0 = fs.start
    for c, rows in zip(contacts, crows, strict=True):
        eq, fr = lay.rows(c.name, inequality=False), lay.rows(f"{c.name}.friction")
        np.testing.assert_array_equal(p.A[eq, :nv], rows.J)
        np.testing.assert_array_equal(p.b[eq], rows.rhs)
        np.testing.assert_array_equal(p.C[fr, f0:f0 + c.n_forces], rows.friction)
        np.testing.assert_array_equal(p.l[fr], 0.0)
        f0 += c.n_forces
    (geometry_rows, formulation_rows), = p.constraint_rows
    lower = np.maximum(formulation_rows.lower, -QP_INFINITY)
    rows = p.row_form()  # the joint bounds row by row, as the geometry gave them
    lim = rows.layout.rows("limits")
    np.testing.assert_array_equal(rows.C[lim, :nv], geometry_rows.J)
    np.testing.assert_array_equal(rows.l[lim], lower)
    assert np.all(rows.u[lim] == QP_INFINITY)
    # folded (qp/column_fold.py): one row +e_j a joint, between its lower row's bound and
    # minus its upper row's (s = -1)
    n = robot.n_joints
    folded = lay.rows(FOLDED_BLOCK)
    np.testing.assert_array_equal(p.C[folded, :nv], geometry_rows.J[:n])
    np.testing.assert_array_equal(p.l[folded], lower[:n])
    np.testing.assert_array_equal(p.u[folded], -lower[n:])
    assert np.isfinite(lower[:n]).any() and (lower[:n] > -QP_INFINITY).any()
    assert (lower[n:] > -QP_INFINITY).any() and (lower[n:] == -QP_INFINITY).any()
    assert formulation_rows.active.any() and not formulation_rows.active.all()
    posture, hand = (t.terms(robot, kin) for t in tasks)
    Q = np.sqrt(hand.weight)[:, None] * hand.J
    H = Q.T @ Q + 1e-4 * np.eye(nv)
    H[posture.selection, posture.selection] += posture.weight
    np.testing.assert_allclose(p.H[:nv, :nv], H, rtol=1e-12, atol=1e-12)
    g = -Q.T @ (np.sqrt(hand.weight) * (hand.desired - hand.drift))
    g[posture.selection] -= posture.weight * (posture.desired - posture.drift)
    np.testing.assert_allclose(p.g[:nv], g, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(p.H[fs, fs], 1e-5 * np.eye(fs.stop - fs.start))
