"""Balance under constraints: a hand driven across the body onto the other arm's elbow.

The generated ``collision_frame`` scenarios whose target is the other arm's elbow
(``campaign.generate.collision_frame``: a frame target at that elbow, unsaturated, kp 20-50, the
distance constraint on the pair) put a joint limit in the way: the hand's shoulder roll stops at
its inward limit, so the target cannot be reached by the arm. The hand task then pulls on the
rest of the robot; with the base orientation task at the frame tasks' weight (100) it rolled the
pelvis through the hips (the controller's own estimate tracked the true roll within 1 deg: a
commanded lean), the CoM went over one foot and the robot fell with every formulation
(seed 0 ``collision_frame_019``, the seed-0 campaign's last fall; seed 1 ``_007``). Holding the
base with ten times the frame tasks' weight (``config.BASE_ORIENTATION``) keeps it up.

Each run is scored from the simulator's ground truth (``run_score``: fall, tilt); what does not
hold yet is a strict xfail naming why.
"""

import numpy as np
import pytest

from controller_pkg.campaign import CAMPAIGN_FORMULATIONS, generate, run_lockstep, score_run
from controller_pkg.scenario import parse_scenario

#: (seed, n, classes, name): the scenarios of the class that fell before.
CASES = {
    "campaign_s0_019": (0, 30, None, "collision_frame_019"),
    "class_s0_000": (0, 20, ("collision_frame",), "collision_frame_000"),
    "class_s1_007": (1, 20, ("collision_frame",), "collision_frame_007"),
}

#: Largest tilt of the true base from the vertical [deg] (a fall is scored at 10).
MAX_TILT_DEG = 5.0

#: Runs that still fall: the hand keeps pulling the waist into its roll limit with the CoM over
#: one foot, whose deceleration (a joint-limit row) then needs a CoP beyond that foot's edge:
#: the hard QP is infeasible and the relaxation gives up balance.
STILL_FALLS = {("campaign_s0_019", "viability"), ("class_s0_000", "viability"),
               ("class_s1_007", "viability"), ("class_s0_000", "adaptive_gains")}


def _params():
    for case in CASES:
        for formulation in CAMPAIGN_FORMULATIONS:
            marks = ([pytest.mark.xfail(strict=True, reason="waist limit vs balance: the hard "
                                        "QP is infeasible, balance relaxed (module docstring)")]
                     if (case, formulation) in STILL_FALLS else [])
            yield pytest.param(case, formulation, marks=marks, id=f"{case}-{formulation}")


@pytest.mark.parametrize(("case", "formulation"), list(_params()))
def test_a_hand_driven_across_the_body_into_a_joint_limit_stays_upright(case, formulation):
    seed, n, classes, name = CASES[case]
    g = next(g for g in generate(n, seed, classes=classes) if g.name == name)
    assert "ELBOW" in g.raw["controller"]["constraints"]["collision"]["pairs"][0][0]
    score = score_run(run_lockstep(parse_scenario(g.raw, formulation)), g.scenario_class,
                      g.compatible)
    assert not score.fell, (f"fell: tilt {np.rad2deg(score.max_tilt):.1f} deg, "
                            f"drop {1e3 * score.base_drop:.0f} mm")
    assert np.rad2deg(score.max_tilt) <= MAX_TILT_DEG
    assert score.qp_failures == 0, score.first_failure
