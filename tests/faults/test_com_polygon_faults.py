"""Fault class "CoM polygons outside the feet", over DDS (sim_bridge + qp_controller).

A bound command that would move a CoM polygon off the feet is refused (the polygon stays where
it was) and the robot stays up; a polygon configured off the feet is a start-up error naming it
(tests/controller/test_com_polygon_reach.py).
"""

import pytest
from test_fault_injection import assert_up, matched_publisher, start, status

from constraint_msgs.msg import BoundCommand

# a 10 cm square around the standing CoM (x about 0.04 m); edges listed counter-clockwise from
# the back one: edge 0 is y >= -0.05 (inward normal +y), 1: x <= 0.09, 2: y <= 0.05, 3: x >= -0.01
COM = {"constraints": {"com_box": {"type": "com_polygon",
                               # flat, as ROS parameters are (regrouped by two)
                               "vertices": [-0.01, -0.05, 0.09, -0.05, 0.09, 0.05, -0.01, 0.05],
                               "formulation": {"type": "adaptive_gains", "h_d": 0.03}}}}


@pytest.mark.parametrize("case", ["ahead", "sideways"])
def test_a_bound_command_that_moves_a_com_polygon_off_the_feet_is_refused(
        ros_context, executor, case):
    loop, wire = start(ros_context, executor, controller_params=COM)
    polygon = loop.controller.constraints["com_box"].geometry
    before = polygon.bound.value(0.0)
    pub = matched_publisher(loop, executor, BoundCommand, "/controller/bounds")
    # the far edge first (accepted: the polygon grows), then the near one past the feet's edge
    far, near, value = ((1, 3, 0.3), (2, 0, 0.3))[case == "sideways"]
    pub.publish(BoundCommand(constraint_name="com_box", row=far, bound=-0.5, rate=0.0))
    assert loop.run_for(0.2)
    pub.publish(BoundCommand(constraint_name="com_box", row=near, bound=value, rate=0.05))
    assert loop.run_for(1.0)
    after = polygon.bound.value(0.0)
    s = status(loop)
    assert s.rejected_inputs >= 1
    assert "CoM cannot get there standing" in loop.controller.last_error
    assert after[near] == before[near] and after[far] == -0.5
    wire.check_commands()
    assert_up(loop, "CoM polygon", f"bound command moving it off the feet ({case})",
              "rejected")
