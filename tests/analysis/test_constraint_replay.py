"""The geometry replay: bound events at their sim times, derivatives, flat or nested pairs."""

import numpy as np
import pytest

from controller_pkg.analysis.constraint_replay import regroup_pairs, replay_constraints
from controller_pkg.analysis.errors import AnalysisError
from controller_pkg.analysis.ground_truth import GroundTruth
from controller_pkg.robot_model import RobotModel
from controller_pkg.scenario import parse_scenario

ROBOT = RobotModel.jvrc1()
T0 = 1.0  # sim time of control state 0


def scenario(timeline, constraints=None):
    return parse_scenario({
        "name": "replay", "duration": 2.0,
        "controller": {"constraints": constraints or {"shoulder": {
            "type": "joint_position", "joints": ["L_SHOULDER_P"], "q_min": -1.0,
            "q_max": 1.0, "formulation": {"type": "adaptive_gains", "h_d": 0.1}}}},
        "timeline": timeline})


def truth(joint_q=None, rate=200.0, duration=2.0):
    t = T0 + np.arange(0.0, duration, 1.0 / rate)
    q = np.tile(ROBOT.q_reference, (t.size, 1))
    q[:, 2] = 0.8
    v = np.zeros((t.size, ROBOT.nv))
    if joint_q is not None:
        j = ROBOT.joint_index("L_SHOULDER_P")
        q[:, 7 + j], v[:, 6 + j] = joint_q(t - T0)
    return GroundTruth(t, q, v, ROBOT.joint_names)


def test_bound_events_at_their_sim_times():
    sc = scenario([{"t": 0.3, "bound": "shoulder", "row": 1, "value": 0.5},
                   {"t": 0.5, "bound": "shoulder", "row": 0, "value": -0.8, "rate": 0.4}])
    gt = truth()
    (tr,) = replay_constraints(ROBOT, sc, gt, ["shoulder"], T0)
    t = tr.t - T0
    upper, lower = tr.bound[:, 1], tr.bound[:, 0]
    assert np.all(upper[t < 0.3 - 1e-9] == 1.0) and np.all(upper[t >= 0.3 - 1e-9] == 0.5)
    expected = np.clip(-1.0 + 0.4 * np.maximum(t - 0.5, 0.0), -1.0, -0.8)
    np.testing.assert_allclose(lower, expected, atol=1e-12)
    ramp = (t > 0.5 + 1e-6) & (t < 1.0 - 1e-6)
    np.testing.assert_allclose(tr.bound_rate[ramp, 0], 0.4)
    # robot at rest: hd = -s bd, and the ramp's kinks are not robot acceleration
    np.testing.assert_allclose(tr.hd[:, 0], -tr.bound_rate[:, 0], atol=1e-12)
    np.testing.assert_allclose(tr.hdd, 0.0, atol=1e-9)
    np.testing.assert_array_equal(tr.sign, [1.0, -1.0])
    assert tr.h_d == 0.1 and tr.unit == "rad" and tr.formulation == "adaptive_gains"


def test_true_derivatives_of_a_moving_joint():
    w = 3.0
    gt = truth(lambda s: (0.5 * np.sin(w * s), 0.5 * w * np.cos(w * s)), rate=500.0)
    (tr,) = replay_constraints(ROBOT, scenario([]), gt, ["shoulder"], T0)
    s = tr.t - T0
    np.testing.assert_allclose(tr.h[:, 1], 1.0 - 0.5 * np.sin(w * s), atol=1e-12)
    np.testing.assert_allclose(tr.hd[:, 1], -0.5 * w * np.cos(w * s), atol=1e-12)
    inner = slice(1, -1)
    np.testing.assert_allclose(tr.hdd[inner, 1], 0.5 * w * w * np.sin(w * s[inner]),
                               atol=2e-3)
    np.testing.assert_allclose(tr.value_rate[:, 0], 0.5 * w * np.cos(w * s), atol=1e-12)


def test_flat_and_nested_pairs_agree():
    nested = {"type": "distance", "pairs": [["WAIST_R_S", "R_ELBOW_P_S"]], "delta_min": 0.06,
              "formulation": {"type": "adaptive_gains", "h_d": 0.04}}
    flat = dict(nested, pairs=["WAIST_R_S", "R_ELBOW_P_S"])
    assert regroup_pairs(flat)["pairs"] == nested["pairs"]
    assert regroup_pairs({"vertices": [0, 0, 1, 0, 0, 1]})["vertices"] == [[0, 0], [1, 0],
                                                                            [0, 1]]
    gt = truth(duration=0.05)
    a, b = (replay_constraints(ROBOT, scenario([], {"d": c}), gt, ["d"], T0)[0]
            for c in (nested, flat))
    np.testing.assert_array_equal(a.h, b.h)
    assert 0.05 < a.value[0, 0] < 1.0 and a.unit == "m"


def test_unknown_constraint_is_a_clear_error():
    with pytest.raises(AnalysisError, match="unknown constraint"):
        replay_constraints(ROBOT, scenario([]), truth(duration=0.02), ["nope"], T0)
