r"""The joint order of a ros2_control robot's interfaces, against the simulator's (no ROS).

A ros2_control robot names its joints once, in its hardware description: the
forward_command_controller's ``joints`` parameter orders the commands (a
std_msgs/Float64MultiArray of q*, no names, no stamp) and joint_state_broadcaster publishes
/joint_states in the hardware's order. With :math:`\pi` that order as simulator indices,

.. math:: \text{command}[i] = q^*_{\pi(i)}, \qquad \text{joint\_states.position}[i] = q_{\pi(i)}

A command of the wrong length names no joint: it is passed on with the layout's names, so the
command guard rejects it as a length mismatch (counted), as it rejects any malformed command.
"""

from collections.abc import Sequence

import numpy as np

from controller_pkg.joint_order import permutation_problem
from sim_bridge.errors import SimulatorConfigurationError


class Ros2ControlLayout:
    """The interface joint order (see the module docstring).

    Args:
        sim_joints: the simulator's joint names, in its order.
        joints: the robot's interface order (empty: the simulator's order).

    Attributes:
        names: joint names in the interface order.
        index: simulator index of each interface joint, shape (n,).

    Raises:
        SimulatorConfigurationError: ``ros2_control.joints`` names an unknown joint, repeats one
            or leaves one out.
    """

    def __init__(self, sim_joints: Sequence[str], joints: Sequence[str] = ()):
        sim = tuple(sim_joints)
        order = tuple(joints) or sim
        problem = permutation_problem(sim, order)
        if problem:
            raise SimulatorConfigurationError(
                "ros2_control.joints",
                f"must list each of the simulator's {len(sim)} joints once; {problem}")
        self.names = order
        self.index = np.array([sim.index(j) for j in order])

    def to_interface(self, values: np.ndarray) -> np.ndarray:
        """Simulator-ordered values, shape (n,), in the interface order."""
        return np.asarray(values)[self.index]
