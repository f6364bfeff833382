"""The shipped robots' scenarios, short, in lockstep: no fall, constraints held, no QP failure.

Each run plays a scenario of ``scenarios/<robot>/`` (on ``robots/<robot>.yaml``: the Unitree
G1, and PAL's Talos, whose IMU is on the torso, past two joints) with every node in this
process, records it and analyses the bag from the simulator's ground truth. Falls are judged
from the true base (a drop of 5 cm or a tilt of 10 degrees from the start pose).
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import deserialize_message

from constraint_msgs.msg import ControllerStatus
from controller_pkg.analysis.run_analysis import analyze_run
from controller_pkg.campaign.campaign import _with_activation
from controller_pkg.recording.bag_reader import BagReader
from controller_pkg.ros.scenario_runner import run_in_process
from controller_pkg.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
DURATION = 3.0  # [s]: the targets start at 0.5 s; the constraints are active from about 1 s

#: robot/scenario -> (constraint rows that must be driven to their bound, tolerated violation)
CASES = {
    "g1/iva_collision": ({"pelvis_contour_link/right_wrist_yaw_link",
                          "pelvis_contour_link/left_wrist_yaw_link"}, 2e-3),  # [m]
    "g1/joint_limits": ({"right_elbow_joint:lower", "left_elbow_joint:upper",
                         "left_wrist_pitch_joint:upper", "waist_roll_joint:upper"}, 0.01),  # [rad]
    "talos/iva_collision": ({"torso_2_link/arm_right_7_link",
                             "torso_2_link/arm_left_7_link"}, 2e-3),
    "talos/joint_limits": ({"arm_left_4_joint:upper", "arm_right_4_joint:upper",
                            "arm_left_7_joint:upper", "torso_2_joint:lower"}, 0.01),
}


@pytest.mark.parametrize("formulation", ["adaptive_gains", "velocity_damper", "viability"])
@pytest.mark.parametrize("name", sorted(CASES))
def test_robot_scenario_holds_its_constraints_without_falling(tmp_path, name, formulation):
    check_run(tmp_path, name, load_scenario(SCENARIOS / f"{name}.yaml", formulation))


@pytest.mark.parametrize("name", sorted(CASES))
def test_robot_rows_reach_their_bound_with_the_binding_entry(tmp_path, name):
    """The opt-in binding entry (``activation: binding``) on the scenario's rows: its double
    pole converges at the paper's rate, so the same rows reach their bound in the same 3 s
    (with eq. 27's margin gains latched at the entry, on their slow pole, they were left
    2.9 mm and 8-15 mrad out: 4 failures)."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml", "adaptive_gains")
    controller = _with_activation(scenario.controller, "binding")
    assert any(f.get("activation") == "binding" for f in
               (c["formulation"] for c in controller["constraints"].values()))
    check_run(tmp_path, name, dataclasses.replace(scenario, controller=controller))


def check_run(tmp_path, name, scenario):
    """Play ``scenario`` for DURATION and assert the module docstring's criteria."""
    run_in_process(dataclasses.replace(scenario, duration=DURATION), tmp_path)
    m = analyze_run(tmp_path).metrics
    driven, tolerance = CASES[name]
    formulation = scenario.formulation
    print(f"{name} {formulation}: drop {1e3 * m.fall.max_drop:.1f} mm, tilt "
          f"{np.rad2deg(m.fall.max_tilt):.2f} deg, QP failures {m.qp_failures}")
    for r in m.rows:
        print(f"  {r.row}: min h {r.min_h:.3g} {r.unit}, violation {r.max_violation:.3g}, "
              f"active {r.time_active:.2f} s")
    assert not m.fall.fell
    # no sensor sample was replaced: Talos's torso IMU, read through the torso joints, agrees
    # with the feet (taken for the base's, it would tilt 12 degrees from them)
    *_, last = BagReader(tmp_path / "bag").messages(["/controller/status"])
    status = deserialize_message(last.data, ControllerStatus)
    assert (status.measurement_outliers, status.measurement_faults) == (0, 0)
    assert m.qp_failures == 0
    assert all(r.max_violation <= tolerance for r in m.rows)
    reached = {r.row for r in m.rows if r.time_active > 1.0 and r.min_h < 0.1 * tolerance + 1e-3}
    assert reached == driven  # each driven row was pushed to its bound, and only those
