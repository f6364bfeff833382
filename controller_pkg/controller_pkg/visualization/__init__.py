r"""What a viewer draws of the robot and its constraints, without ROS.

Two products, converted to messages by the nodes:

- **link poses** (:class:`LinkPoses`): the world pose of every URDF link, one transform per
  link from ``world`` (a flat tree: ``world -> link``), from the controller's kinematics or from
  a configuration (the simulator's ground truth);
- **markers** (:class:`ConstraintMarkers`): per constraint, drawn where the cycle's rows put
  it and coloured by each row's h (:func:`h_colors`): magenta when violated (h < 0), from red at
  the bound to green at the activation margin h_d,

  .. math:: s = \mathrm{clip}(h / h_d, 0, 1), \quad \text{rgb} = (1 - s,\ 0.8 s,\ 0.1)

  plus the CoM and the support polygon of the feet.

:func:`robot_description` gives the URDF with mesh URIs a viewer resolves (``file://``);
:class:`RateDecimator` picks the cycles that publish them (their rate is below the control
rate, on a grid of the stamps).
"""

from controller_pkg.visualization.constraint_markers import MARKER_BUILDERS, ConstraintMarkers
from controller_pkg.visualization.link_poses import LinkPoseArray, LinkPoses
from controller_pkg.visualization.marker import Marker, MarkerKind, h_colors
from controller_pkg.visualization.rate_decimator import RateDecimator
from controller_pkg.visualization.robot_description import resolve_mesh_uri, robot_description

__all__ = [
    "MARKER_BUILDERS",
    "ConstraintMarkers",
    "LinkPoseArray",
    "LinkPoses",
    "Marker",
    "MarkerKind",
    "RateDecimator",
    "h_colors",
    "resolve_mesh_uri",
    "robot_description",
]
