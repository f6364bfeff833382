"""Where the controller's guarded command goes: our /joint_commands, or a ros2_control robot.

Both outputs take the command the library's command guard let through (the guard is the last
stage whatever the interface) and only change its wire form:

- ``joint_commands``: sensor_msgs/JointState on ``/joint_commands``, q*, qd* (and tau) by joint
  name, stamped with the state it answers (a lockstep simulator matches it by stamp);
- ``forward_command``: std_msgs/Float64MultiArray of q* on a ros2_control
  forward_command_controller's ``~/commands`` topic (e.g. a ``JointGroupPositionController``
  named ``forward_position_controller``), in the joint order of that controller's ``joints``
  parameter. The message has no stamp and no velocity: a robot's controller_manager applies the
  latest one at its next update.
"""

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from controller_pkg.errors import ConfigurationError
from controller_pkg.joint_order import permutation_problem
from controller_pkg.ros.joint_state_serializer import JointStateSerializer

#: Values of the ``command_interface`` parameter.
INTERFACES = ("joint_commands", "forward_command")


class JointCommandOutput:
    """JointState commands on /joint_commands, by name and stamped (serialized from a template).

    Args:
        joint_names: the model's actuated joints, in the order of the command arrays.
    """

    topic = "/joint_commands"
    msg_type = JointState  # published as serialized bytes

    def __init__(self, joint_names):
        self._full = JointStateSerializer(joint_names)
        self._hold = JointStateSerializer(joint_names, ("position", "velocity"))

    def message(self, stamp, q: np.ndarray, qd: np.ndarray, tau: np.ndarray | None = None):
        """The command answering the state stamped ``stamp`` (tau None: not sent)."""
        if tau is None:
            return self._hold.serialize(stamp.sec, stamp.nanosec, q, qd)
        return self._full.serialize(stamp.sec, stamp.nanosec, q, qd, tau)


class ForwardCommandOutput:
    """Float64MultiArray position commands for a ros2_control forward_command_controller.

    Args:
        joint_names: the model's actuated joints, in the order of the command arrays.
        topic: the forward controller's commands topic.
        joints: that controller's joint order (empty: the model's order).

    Raises:
        ConfigurationError: ``forward_command.joints`` names an unknown joint, repeats one, or
            leaves one of the model's joints out (each would drive the wrong motor or none).
    """

    msg_type = Float64MultiArray

    def __init__(self, joint_names, topic: str, joints=()):
        model = tuple(joint_names)
        order = tuple(joints) or model
        problem = permutation_problem(model, order)
        if problem:
            raise ConfigurationError(
                "forward_command.joints",
                f"must list each of the model's {len(model)} actuated joints once, in the "
                f"forward controller's order; {problem}")
        if not topic.strip():
            raise ConfigurationError("forward_command.topic", "is empty")
        self.topic = topic
        self.joints = order
        self._index = np.array([model.index(j) for j in order])
        self._layout = [MultiArrayDimension(label="joints", size=len(order), stride=len(order))]

    def message(self, stamp, q: np.ndarray, qd: np.ndarray, tau: np.ndarray | None = None):
        """q* in the forward controller's joint order (stamp, qd* and tau are not carried)."""
        del stamp, qd, tau
        msg = Float64MultiArray(data=np.asarray(q, dtype=float)[self._index].tolist())
        msg.layout.dim = self._layout
        return msg


def make_output(interface: str, joint_names, topic: str = "", joints=()):
    """The output for the ``command_interface`` parameter's value.

    Raises:
        ConfigurationError: an unknown interface, or a bad forward-command parameter.
    """
    if interface == "joint_commands":
        return JointCommandOutput(joint_names)
    if interface == "forward_command":
        return ForwardCommandOutput(joint_names, topic, joints)
    raise ConfigurationError("command_interface",
                             f"'{interface}' is not one of {', '.join(INTERFACES)}")
