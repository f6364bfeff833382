"""The ros2_control joint order against the simulator's (no ROS)."""

import numpy as np
import pytest

from sim_bridge.errors import SimulatorConfigurationError
from sim_bridge.ros2_control_layout import Ros2ControlLayout

SIM = ("A", "B", "C")


def test_values_are_reordered_into_the_interface_order():
    layout = Ros2ControlLayout(SIM, ["C", "A", "B"])
    assert layout.names == ("C", "A", "B")
    assert layout.to_interface(np.array([1.0, 2.0, 3.0])).tolist() == [3.0, 1.0, 2.0]
    assert Ros2ControlLayout(SIM).names == SIM


@pytest.mark.parametrize(("joints", "word"), [
    (["A", "B"], "missing"), (["A", "B", "C", "D"], "unknown"), (["A", "B", "C", "A"],
                                                                  "repeated")])
def test_a_bad_order_names_the_parameter(joints, word):
    with pytest.raises(SimulatorConfigurationError, match=rf"ros2_control\.joints.*{word}"):
        Ros2ControlLayout(SIM, joints)
