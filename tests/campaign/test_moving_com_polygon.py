"""Adaptive gains on moving CoM polygons (issue 11 items 2-3), played in lockstep on JVRC-1.

The three ``com_polygon_moving`` scenarios of the seed-0 campaign (30 x 4 s, the benchmark's):
a hand reaches far ahead while the CoM rectangle slides 1-2.5 cm in x. Before every latch kept
within the row's achievable deceleration, the bound events' re-latches asked the CoM for up to
3.7 m/s^2 (the ZMP allows about 0.7-1.3): _004 and _013 fell (85 and 191 held cycles).
"""

import functools

import pytest

from controller_pkg.campaign import generate, run_lockstep, score_run
from controller_pkg.campaign.claims_table import ADAPTIVE
from controller_pkg.scenario import parse_scenario

SEED, N, DURATION = 0, 30, 4.0


@functools.cache
def moving_polygons():
    return {g.name: g for g in generate(N, SEED, DURATION)
            if g.scenario_class == "com_polygon_moving"}


#: Since the default joint-limit rows and base orientation task: up, more upright (tilt 0.082
#: and 0.070 rad against 0.163 and 0.135), violation 1.1 and 0.02 mm, but relaxed cycles: 655
#: and 651 (from 0.73 s on) with either default alone; 43 and 189 since the stance legs' rows
#: have no deceleration figure (acceleration_capacity) and the hard QP is retried every
#: settle_cycles while relaxing; 21 and 42 since a retry's inner iterations are capped at the
#: budget's prediction (solve_budget, strict: at ProxQP's own inner cap it got 5 outer
#: iterations and failed every time, taking 1-4 inner ones per outer). No rows were
#: incompatible (the hard QP was feasible at every relaxed cycle): what is left is the first
#: hard cycle at 0.73 s out of its budget's iterations (101 inner over 14 outer) and the
#: settle_cycles (20) answered by the relaxation after it, whose slacks (0.5-2 % of a CoM row,
#: its task weight times the row's multiplier) count as relaxed.
RELAXED = pytest.mark.xfail(strict=True, reason="a hard cycle out of its budget's iterations, "
                            "then settle_cycles answered by the relaxation (see RELAXED)")
NAMES = ["com_polygon_moving_004", "com_polygon_moving_013", "com_polygon_moving_022"]


@functools.cache
def score(name):
    g = moving_polygons()[name]
    s = score_run(run_lockstep(parse_scenario(g.raw, ADAPTIVE)), g.scenario_class,
                  g.compatible)
    print(f"{name}: fell {s.fell}, tilt {s.max_tilt:.3f} rad, QP failures {s.qp_failures}, "
          f"relaxed {s.relaxed_cycles}, violation {s.violation_m}, tracking {s.tracking_m}, "
          f"HF {s.hf_chattering:.3g}")
    return s


@pytest.mark.parametrize("name", NAMES)
def test_adaptive_gains_stay_up_on_a_moving_com_polygon(name):
    s = score(name)
    assert not s.fell
    assert s.qp_failures == 0  # none left unhandled (relaxed cycles are reported: below)
    # the target; measured 1.4, 1.2 and 1.2 mm from the ground truth (2.5 mm with
    # half the ZMP's room instead of 80 %); 1.8, 0.2 and 1.2 mm with the default rows; 1.1,
    # 0.3 and 0.9 mm with the rule per geometry
    assert s.violation_m is not None and s.violation_m <= 2e-3


@pytest.mark.parametrize("name", [pytest.param(NAMES[0], marks=RELAXED),
                                  pytest.param(NAMES[1], marks=RELAXED), NAMES[2]])
def test_adaptive_gains_never_ask_a_moving_com_polygon_beyond_the_robot(name):
    assert score(name).relaxed_cycles == 0
