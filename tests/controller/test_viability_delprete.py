"""Del Prete's viability formulation against a port of TSID's TaskJointPosVelAccBounds.

The port below follows TSID's scalar C++ (``computeAccLimitsFromPosLimits``,
``computeAccLimitsFromViability``, ``computeAccLimits``) line for line in joint space, with
both position bounds, the time step as a parameter (TSID's constructor passes 2 dt; we use dt)
and TSID's acceleration and velocity bounds off. Each side of the joint range is one row of
ours: the lower row h = q - q_min (hdd = qdd), the upper row h = q_max - q (hdd = -qdd).
"""

import math

import numpy as np
import pytest
from test_formulation_rows import rows  # the rows builder of the formulation tests

from controller_pkg.constraints import ConstraintKind
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.formulations import FORMULATIONS, Viability, ViabilityDelPrete

DT = 0.005
BIG = 1e10


def tsid_bounds(q, dq, q_min, q_max, dd_max, dt):
    """TSID's (ddqLB, ddqUB) for one joint, position and viability bounds imposed."""
    two_dt_sq = 2.0 / (dt * dt)
    # computeAccLimitsFromPosLimits
    max_q3 = two_dt_sq * (q_max - q - dt * dq)
    min_q3 = two_dt_sq * (q_min - q - dt * dq)
    lb_pos, ub_pos = -BIG, BIG
    minus_dq_over_dt = -dq / dt
    if dq <= 0.0:
        ub_pos = max_q3
        if min_q3 < minus_dq_over_dt:
            lb_pos = min_q3
        elif q != q_min:
            lb_pos = max(dq * dq / (2.0 * (q - q_min)), minus_dq_over_dt)
        else:
            lb_pos = 0.0
    else:
        lb_pos = min_q3
        if max_q3 > minus_dq_over_dt:
            ub_pos = max_q3
        elif q != q_max:
            ub_pos = min(-(dq * dq) / (2 * (q_max - q)), minus_dq_over_dt)
        else:
            ub_pos = 0.0
    # computeAccLimitsFromViability
    dt_square = dt * dt
    two_a = 2 * dt_square
    b_1 = 2 * dt * dq + dd_max * dt_square
    b_2 = 2 * dt * dq - dd_max * dt_square
    c_1 = dq * dq - 2 * dd_max * (q_max - (q + dt * dq))
    delta_1 = b_1 * b_1 - 2 * two_a * c_1
    c_2 = dq * dq - 2 * dd_max * ((q + dt * dq) - q_min)
    delta_2 = b_2 * b_2 - 2 * two_a * c_2
    ddq_1 = (-b_1 + math.sqrt(delta_1)) / two_a if delta_1 >= 0.0 else minus_dq_over_dt
    ddq_2 = (-b_2 - math.sqrt(delta_2)) / two_a if delta_2 >= 0.0 else minus_dq_over_dt
    ub_via = max(ddq_1, minus_dq_over_dt)
    lb_via = min(ddq_2, minus_dq_over_dt)
    # computeAccLimits: the most conservative of the imposed bounds (vel/acc off: +-BIG)
    lb = max(lb_pos, lb_via, -BIG, -BIG)
    ub = min(ub_pos, ub_via, BIG, BIG)
    return lb, ub


def states(n=400, seed=3):
    """Joint states in and around a 1 rad range, fast and slow, some at or past a bound."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-0.1, 1.1, n)
    dq = rng.choice([0.05, 0.5, 3.0], n) * rng.standard_normal(n)
    q[:8] = [0.0, 1.0, 0.0, 1.0, 0.01, 0.99, 0.5, 0.5]
    dq[:8] = [0.0, 0.0, -0.3, 0.3, -0.25, 0.25, 0.0, 0.0]
    return q, dq


@pytest.mark.parametrize("a", [2.0, 12.0, 60.0])
def test_rows_equal_tsid_port_row_for_row(a):
    q_min, q_max = 0.0, 1.0
    q, dq = states()
    form = ViabilityDelPrete(a)
    drift = 0.7
    lower_row = form.rows(rows(q - q_min, dq, drift), DT)
    upper_row = form.rows(rows(q_max - q, -dq, drift), DT)
    for i in range(q.size):
        # one-sided TSID: the other bound far away so that only this side acts
        lb, _ = tsid_bounds(q[i], dq[i], q_min, BIG, a, DT)
        _, ub = tsid_bounds(q[i], dq[i], -BIG, q_max, a, DT)
        assert lower_row.lower[i] == pytest.approx(lb - drift, rel=1e-9, abs=1e-6), i
        assert upper_row.lower[i] == pytest.approx(-ub - drift, rel=1e-9, abs=1e-6), i
        # two-sided TSID gives the same bounds wherever its two sides do not conflict
        lb2, ub2 = tsid_bounds(q[i], dq[i], q_min, q_max, a, DT)
        if lb2 <= ub2:
            assert lb2 == pytest.approx(lb, rel=1e-9, abs=1e-6)
            assert ub2 == pytest.approx(ub, rel=1e-9, abs=1e-6)
    assert lower_row.active.all() and upper_row.active.all()


def test_issue_example_no_forced_deceleration_where_viable():
    # eq. 21 (h_d 0.04) first activating at h 0.01, hd -0.25 forces +25 rad/s^2 of
    # deceleration; Del Prete's bound with a = 12 still allows -39 (towards the bound).
    eq21 = Viability(0.04).rows(rows([0.01], [-0.25]), DT).lower[0]
    lower = ViabilityDelPrete(12.0).rows(rows([0.01], [-0.25]), DT).lower[0]
    assert eq21 == pytest.approx(25.0)
    assert lower == pytest.approx(-39.06, abs=0.01)
    assert lower == pytest.approx(tsid_bounds(0.01, -0.25, 0.0, BIG, 12.0, DT)[0])


def test_next_state_is_viable_and_twice_dt_is_more_conservative():
    # Applying the bound for one step leaves a state that can still stop at a (the claim).
    a = 10.0
    q, dq = states(seed=5)
    viable = dq * dq <= 2 * a * np.maximum(q, 0.0) + 1e-12
    viable &= q >= 0.0
    lo = ViabilityDelPrete(a).rows(rows(q, dq), DT).lower
    h1 = q + DT * dq + 0.5 * DT**2 * lo
    hd1 = dq + DT * lo
    ok = viable & (hd1 < 0)
    assert np.all(hd1[ok] ** 2 <= 2 * a * h1[ok] * (1 + 1e-9) + 1e-12)
    assert np.all(h1[viable] >= -1e-12)
    # TSID's 2 dt looks further ahead: never a looser bound on a viable state
    lo2 = ViabilityDelPrete(a).rows(rows(q, dq), 2 * DT).lower
    assert np.all(lo2[viable] >= lo[viable] - 1e-9)
    assert np.any(lo2[viable] > lo[viable] + 1e-3)


def test_velocity_rows_and_config():
    c = rows([0.02, -0.01], np.nan, drift=0.5, kind=ConstraintKind.VELOCITY)
    out = ViabilityDelPrete(5.0).rows(c, DT)
    np.testing.assert_allclose(out.lower, -c.h / DT - 0.5)
    f = FORMULATIONS["viability_delprete"].from_config({"max_deceleration": 4, "h_d": 0.04})
    assert f.max_deceleration == 4.0 and f.h_d == 0.04
    for cfg, field in (({}, "f.max_deceleration"), ({"max_deceleration": 0.0},
                                                    "f.max_deceleration"),
                       ({"max_deceleration": 1.0, "h_d": -1}, "f.h_d"),
                       ({"max_deceleration": 1.0, "xi": 1}, "f.xi")):
        with pytest.raises(ConstraintDefinitionError) as err:
            FORMULATIONS["viability_delprete"].from_config(cfg, name="f")
        assert err.value.parameter == field
